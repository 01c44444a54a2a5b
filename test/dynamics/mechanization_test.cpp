// The acceptance test for the truth: an ideal IMU (ideal_imu at 100 Hz) generated from
// each trajectory and fed through the strapdown mechanization (2.32)-(2.36) reproduces the
// truth within 1 cm in position and 1e-5 rad in attitude after 60 s: for the lead straight and
// level, the lead in a 30 deg banked turn, and the wing behind the turning lead at pre-contact
// and during a pre-contact -> contact transition. (The tolerances are the requirement:
// any inconsistency between the truth's kinematics and its IMU truth at the level of the
// physics modelled -- Coriolis ~0.03 m/s^2, transport rate ~6e-3 m/s^2, a lever arm in a
// rotating frame ~0.05 m/s^2 -- would leave metres of position error after 60 s.)
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/dynamics/truth.hpp>
#include <prenav/geo/rotation.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/ins/strapdown.hpp>

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <memory>

using prenav::geo::kDegToRad;

namespace prenav::dynamics {
namespace {

struct Errors {
  double position_m;
  double velocity_m_per_s;
  double attitude_rad;
};

Errors mechanize(const Trajectory& truth, double duration_s, double rate_hz) {
  const double dt = 1.0 / rate_hz;
  const auto n = static_cast<int>(std::lround(duration_s * rate_hz));
  ins::Strapdown ins(truth.at(0.0).nav_state());
  for (int k = 1; k <= n; ++k) ins.step(ideal_imu(truth, k * dt, dt));
  const BodyTruth end = truth.at(n * dt);
  const ins::NavState& s = ins.state();
  EXPECT_NEAR(s.t_s, n * dt, 1e-9);
  return Errors{(s.p_eb_e - end.p_eb_e).norm(), (s.v_eb_e - end.v_eb_e).norm(),
                geo::log_so3(s.C_b_e * end.C_b_e.transpose()).norm()};
}

void expect_reproduced(const Trajectory& truth, const char* name) {
  const Errors e = mechanize(truth, 60.0, 100.0);
  std::printf("%-34s after 60 s: |dp| = %.3e m, |dv| = %.3e m/s, |dphi| = %.3e rad\n", name,
              e.position_m, e.velocity_m_per_s, e.attitude_rad);
  EXPECT_LT(e.position_m, 0.01) << name;
  EXPECT_LT(e.attitude_rad, 1e-5) << name;
}

LevelFlightConfig straight() {
  LevelFlightConfig c;
  c.lat_rad = 39.78 * kDegToRad;
  c.lon_rad = -84.05 * kDegToRad;
  c.h_m = 7620.0;
  c.heading_rad = 30.0 * kDegToRad;
  c.speed_m_per_s = 200.0;
  c.duration_s = 70.0;
  return c;
}

LevelFlightConfig turn() {
  LevelFlightConfig c = straight();
  c.bank_rad = 30.0 * kDegToRad;
  return c;
}

TEST(Mechanization, IdealImuReproducesStraightAndLevelLead) {
  expect_reproduced(LevelFlight(straight()), "lead straight and level");
}

TEST(Mechanization, IdealImuReproducesTurningLead) {
  expect_reproduced(LevelFlight(turn()), "lead 30 deg banked turn");
}

TEST(Mechanization, IdealImuReproducesWingAtPrecontactBehindTurningLead) {
  const Formation wing(std::make_shared<LevelFlight>(turn()), FormationGeometry{},
                       FormationSchedule::hold(FormationPosition::kPrecontact));
  expect_reproduced(wing, "wing pre-contact, turning lead");
}

TEST(Mechanization, IdealImuReproducesWingInTransitionBehindTurningLead) {
  const Formation wing(std::make_shared<LevelFlight>(turn()), FormationGeometry{},
                       FormationSchedule::transition(10.0, 30.0, FormationPosition::kPrecontact,
                                                     FormationPosition::kContact));
  expect_reproduced(wing, "wing transition, turning lead");
}

TEST(Mechanization, IdealImuReproducesWingInTransitionBehindStraightLead) {
  const Formation wing(std::make_shared<LevelFlight>(straight()), FormationGeometry{},
                       FormationSchedule::transition(10.0, 30.0, FormationPosition::kPrecontact,
                                                     FormationPosition::kContact));
  expect_reproduced(wing, "wing transition, straight lead");
}

// ideal_imu's quadrature itself: 4-point Gauss-Legendre integrates polynomials of degree <= 7
// exactly, so on a synthetic trajectory with such rates the increments are exact to rounding.
class PolynomialRates : public Trajectory {
 public:
  BodyTruth at(double t_s) const override {
    BodyTruth b;
    b.t_s = t_s;
    b.omega_ib_b = Eigen::Vector3d(std::pow(t_s, 7), 3.0 * t_s * t_s, 1.0);
    b.f_ib_b = Eigen::Vector3d(std::pow(t_s, 5) - t_s, 2.0, std::pow(t_s, 6));
    return b;
  }
};

TEST(IdealImu, IncrementsAreExactForPolynomialRatesOfDegreeSeven) {
  const PolynomialRates p;
  const double t = 1.3;
  const double dt = 0.4;
  const double a = t - dt;
  auto integral = [&](int k) { return (std::pow(t, k + 1) - std::pow(a, k + 1)) / (k + 1); };
  const ins::ImuSample s = ideal_imu(p, t, dt);
  EXPECT_EQ(s.t_s, t);
  EXPECT_EQ(s.dt_s, dt);
  // Rounding: a few eps of the largest term (t^8 / 8 ~ 1).
  EXPECT_NEAR(s.dtheta_ib_b.x(), integral(7), 1e-14);
  EXPECT_NEAR(s.dtheta_ib_b.y(), 3.0 * integral(2), 1e-14);
  EXPECT_NEAR(s.dtheta_ib_b.z(), dt, 1e-15);
  EXPECT_NEAR(s.dv_ib_b.x(), integral(5) - integral(1), 1e-14);
  EXPECT_NEAR(s.dv_ib_b.y(), 2.0 * dt, 1e-15);
  EXPECT_NEAR(s.dv_ib_b.z(), integral(6), 1e-14);
}

}  // namespace
}  // namespace prenav::dynamics
