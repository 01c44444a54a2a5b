// The method is modular in the aircraft (thesis 2.9.1; issue 14): the KC-46A-like tanker of
// scripts/make_tanker_model.py brings its own boom (so the pre-contact position) and rotation
// pivot through its sidecar, and the shipped scenario behind it tracks on frames the
// prediction did not draw.
#include <prenav/geo/units.hpp>
#include <prenav/render/model.hpp>
#include <prenav/sim/monte_carlo.hpp>
#include <prenav/sim/scenario.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace prenav::sim {
namespace {

const std::string kRoot = PRENAV_SOURCE_DIR;

TEST(SecondTanker, TheFormationAndThePivotComeFromItsSidecar) {
  const Scenario s =
      read_scenario(kRoot + "/config/scenarios/precontact_nav_kc46a.yaml", {kRoot + "/config"});
  const render::ModelFormation f = render::read_model_formation(s.image.model_path);
  ASSERT_TRUE(f.boom_pivot_L_m && f.boom_length_m && f.boom_elevation_deg);
  const dynamics::FormationGeometry& g = s.formation.geometry;
  EXPECT_TRUE(g.boom_pivot_L_m.isApprox(*f.boom_pivot_L_m));
  EXPECT_DOUBLE_EQ(g.boom_length_m, *f.boom_length_m);
  EXPECT_NEAR(g.boom_elevation_rad, *f.boom_elevation_deg * geo::kDegToRad, 1e-12);
  // Its nozzle is behind its own tail (50.5 m long), not the KC-135's 41.5 m: the receiver is
  // not left inside the fuselage or 10 m off the boom.
  EXPECT_LT(g.nozzle_L_m().x(), -50.5);
  EXPECT_NEAR(g.nozzle_L_m().x(), dynamics::FormationGeometry{}.nozzle_L_m().x() - 17.2, 0.1);
  // No pivot in the scenario, none in the sidecar: the middle of the model's bounds.
  EXPECT_FALSE(s.image.update.rotation_pivot_L_m.has_value());
  // A scenario's own boom keys win over the model's.
  const Scenario k =
      read_scenario(kRoot + "/config/scenarios/precontact_nav_realistic.yaml", {kRoot + "/config"});
  EXPECT_TRUE(
      k.formation.geometry.boom_pivot_L_m.isApprox(dynamics::FormationGeometry{}.boom_pivot_L_m));
}

TEST(SecondTanker, ItsScenarioTracksOnFramesThePredictionDidNotDraw) {
  Scenario s =
      read_scenario(kRoot + "/config/scenarios/precontact_nav_kc46a.yaml", {kRoot + "/config"});
  s.duration_s = 20.0;
  const eval::RunResult r = MonteCarlo(s).run(0);
  int accepted = 0;
  int frames = 0;
  for (const eval::RunSample& x : r.samples) {
    if (x.status == nav::FrameOutcome::kNone) continue;
    ++frames;
    accepted += x.status == nav::FrameOutcome::kAccepted;
    if (x.t_s - r.samples.front().t_s < 10.0) continue;  // acquisition from a P0 draw
    // Tracking: inside 4 filter sigmas on every axis (a 6e-5 chance per component for a
    // consistent filter; the errors here are ~0.1-0.3 m, the sigmas alike).
    for (int a = 0; a < 3; ++a) {
      EXPECT_LE(std::abs(x.err_p_W_m(a)), 4.0 * x.sigma_p_W_m(a)) << "t " << x.t_s << " axis " << a;
      EXPECT_LT(std::abs(x.err_p_W_m(a)), 1.0) << "t " << x.t_s << " axis " << a;
    }
  }
  EXPECT_GE(frames, 19);  // 1 Hz from t = 1 s
  // In the 30-run ensemble 1755 of 1770 updates were accepted (0.8% refused): two refused of
  // 19 would be 13 times that rate.
  EXPECT_GE(accepted, frames - 1);
}

}  // namespace
}  // namespace prenav::sim
