// Parity: properties any machine can check (issue 21). Until it, this file compared the image
// simulation with a run recorded on one machine, and a fresh clone on another x86-64 failed
// at row 1 (0.8 mm apart by row 59) although every fingerprint of the arithmetic matched: the
// image search turns one pixel rounded the other way into a step of its pattern, so an image
// run is the same bit for bit only on the arithmetic it was recorded on. Two properties now:
//
//  1. The pinned run (the PX4 ECL way): run 0 of a scenario with the synthetic pose sensor
//     (test/data/golden/precontact_nav_synthetic.yaml: the INS, the lead model, the filter,
//     the NIS gate and the initial error, no renderer and no search) against the file recorded
//     by this tree, every status exactly and every number to a tolerance derived from what a
//     machine can change: IEEE arithmetic is the same everywhere (no fast-math, no FMA
//     contraction in the x86-64 baseline the project builds for), libm is not - glibc picks
//     FMA or plain variants of sin, cos, exp, ... by the CPU, and another libm may differ in
//     the last bit. Measured on the recording machine (x86-64 with AVX-512, GCC 12 -O3), this
//     run with the plain variants (GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F)
//     against the FMA ones: 1900 of 3700 numbers bit-identical, the largest differences
//     3.6e-10 m, 4.3e-10 deg, NEES 9.3e-9 and NIS 1.7e-8, the statuses the same. The filter
//     is a contraction (a last-bit change of its input decays, it does not grow), so the
//     tolerances are those differences times a few hundred: 1e-7 m and 1e-7 deg (and 1e-7
//     relative to a number's size), NEES and NIS 1e-5. Any change of the filter's behaviour
//     - a gate, a Jacobian, a noise term, a step - moves numbers by millimetres or statuses
//     outright and fails here. A re-record is done only for an intended change of behaviour,
//     with the reason in the file's history (recorded by `prenav_sim
//     test/data/golden/precontact_nav_synthetic.yaml --runs 1 --no-plots --out OUT`).
//  2. The image pipeline's determinism: run 0 of the image scenario twice in one process and
//     once inside a two-thread ensemble beside run 1, bit for bit (the same arithmetic by
//     construction: the renderers are per thread, nothing is shared between runs).
#include <prenav/eval/run_log.hpp>
#include <prenav/sim/monte_carlo.hpp>
#include <prenav/sim/scenario.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>

namespace prenav::sim {
namespace {

const std::string kGolden = std::string(PRENAV_SOURCE_DIR) + "/test/data/golden/";

bool same_double(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0 || (std::isnan(a) && std::isnan(b));
}

// a and b the same to rounding: both NaN, or within abs_tol + rel_tol |b| (see the top).
::testing::AssertionResult close(double a, double b, double abs_tol, double rel_tol,
                                 const std::string& what) {
  if ((std::isnan(a) && std::isnan(b)) || std::abs(a - b) <= abs_tol + rel_tol * std::abs(b)) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << what << ": " << a << " here, " << b << " pinned";
}
constexpr double kTolM = 1e-7;    // position, residual, sigma [m]
constexpr double kTolDeg = 1e-7;  // attitude [deg] (1e-7 deg is 2e-8 m at 15 m)
constexpr double kRelTol = 1e-7;  // every number relative to its size
constexpr double kTolNis = 1e-5;  // NEES and NIS

// Every number of every row (the columns the run file holds).
template <typename Check>
void for_each_number(const eval::RunSample& a, const eval::RunSample& b, Check&& check) {
  check(a.t_s, b.t_s, kTolM, "t");
  for (int i = 0; i < 3; ++i) {
    const std::string ax = "[" + std::to_string(i) + "]";
    check(a.truth_p_W_m(i), b.truth_p_W_m(i), kTolM, "truth" + ax);
    check(a.est_p_W_m(i), b.est_p_W_m(i), kTolM, "est" + ax);
    check(a.truth_rpy_deg(i), b.truth_rpy_deg(i), kTolDeg, "truth rpy" + ax);
    check(a.est_rpy_deg(i), b.est_rpy_deg(i), kTolDeg, "rpy" + ax);
    check(a.err_p_W_m(i), b.err_p_W_m(i), kTolM, "err" + ax);
    check(a.sigma_p_W_m(i), b.sigma_p_W_m(i), kTolM, "sigma" + ax);
    check(a.err_att_W_deg(i), b.err_att_W_deg(i), kTolDeg, "att err" + ax);
    check(a.sigma_att_W_deg(i), b.sigma_att_W_deg(i), kTolDeg, "att sigma" + ax);
    check(a.res_p_n_m(i), b.res_p_n_m(i), kTolM, "res" + ax);
    check(a.res_rpy_deg(i), b.res_rpy_deg(i), kTolDeg, "res rpy" + ax);
    check(a.pl_W_m(i), b.pl_W_m(i), kTolM, "pl" + ax);
    check(a.pl_att_W_deg(i), b.pl_att_W_deg(i), kTolDeg, "pl att" + ax);
  }
  check(a.pl_radial_m, b.pl_radial_m, kTolM, "pl radial");
  check(a.alert_limit_m, b.alert_limit_m, 0.0, "alert limit");
  check(a.integrity_alert, b.integrity_alert, 0.0, "integrity alert");
  check(a.nees, b.nees, kTolNis, "NEES");
  check(a.nis, b.nis, kTolNis, "NIS");
  check(a.vision_ok, b.vision_ok, 0.0, "vision_ok");
}

TEST(SimParity, SyntheticSensorRunIsThePinnedRun) {
  const Scenario s =
      read_scenario(kGolden + "precontact_nav_synthetic.yaml", {PRENAV_SOURCE_DIR "/config"});
  const eval::RunResult pinned =
      eval::read_run_csv(kGolden + "precontact_nav_synthetic_run_0000.csv");
  const eval::RunResult run = MonteCarlo(s).run(0);
  EXPECT_EQ(run.run_seed, pinned.run_seed);
  ASSERT_EQ(run.samples.size(), pinned.samples.size());
  std::size_t bit_exact = 0;
  int updates = 0;
  for (std::size_t k = 0; k < run.samples.size(); ++k) {
    const eval::RunSample& a = run.samples[k];
    const eval::RunSample& b = pinned.samples[k];
    const std::string at = "row " + std::to_string(k) + " ";
    bool exact = true;
    for_each_number(a, b, [&](double x, double y, double abs_tol, const std::string& what) {
      EXPECT_TRUE(close(x, y, abs_tol, kRelTol, at + what));
      exact = exact && same_double(x, y);
    });
    EXPECT_EQ(a.status, b.status) << at;
    EXPECT_EQ(a.fault, b.fault) << at;
    updates += a.status == nav::FrameOutcome::kAccepted;
    if (exact) ++bit_exact;
  }
  // The run exercises the update: a frame a second from 1 s, the first 5 m off.
  EXPECT_GE(updates, 55);
  RecordProperty("bit_exact_rows",
                 std::to_string(bit_exact) + " of " + std::to_string(run.samples.size()));
}

TEST(SimParity, ImageRunIsTheSameBitForBitAloneTwiceAndInAnEnsemble) {
  Scenario s = read_scenario(PRENAV_SOURCE_DIR "/config/scenarios/precontact_nav_realistic.yaml",
                             {PRENAV_SOURCE_DIR "/config"});
  s.duration_s = 20.0;  // 20 image updates and the acquisition: enough to diverge if it would
  const MonteCarlo mc(s);
  const eval::RunResult first = mc.run(0);
  const eval::RunResult second = mc.run(0);
  const std::vector<eval::RunResult> ensemble = mc.run_all({0, 1}, 2);
  ASSERT_EQ(ensemble.size(), 2u);
  int accepted = 0;
  for (const eval::RunResult* other : {&second, &ensemble[0]}) {
    EXPECT_EQ(other->run_seed, first.run_seed);
    ASSERT_EQ(other->samples.size(), first.samples.size());
    for (std::size_t k = 0; k < first.samples.size(); ++k) {
      const eval::RunSample& a = other->samples[k];
      const eval::RunSample& b = first.samples[k];
      for_each_number(a, b, [&](double x, double y, double, const std::string& what) {
        EXPECT_TRUE(same_double(x, y)) << "row " << k << " " << what << ": " << x << " vs " << y;
      });
      EXPECT_EQ(a.status, b.status) << "row " << k;
      for (int i = 0; i < 6; ++i) EXPECT_TRUE(same_double(a.meas_err(i), b.meas_err(i)));
      accepted += a.status == nav::FrameOutcome::kAccepted;
    }
  }
  EXPECT_GT(accepted, 20);  // the image update ran (of 2 x 20 frames)
  EXPECT_NE(ensemble[1].run_seed, first.run_seed);
}

}  // namespace
}  // namespace prenav::sim
