// The sigma-point search (thesis 5.2.2, with the full normal equations of its 13 tiles, see
// src/update/sigma_point_search.cpp) against a Monte Carlo of its own error: 30 tracking
// updates per case at poses scattered 0.3 m / 0.3 deg around a base pose, each predicted with
// an error drawn from the 3 cm / 0.05 deg prior it is given (testing::calibrate). Seeds and
// base poses are not those the R floor and min_residual_sigma were calibrated on (the
// Gauss-Newton search's: precontact_pose/contact_pose, seeds 7-10), nor those the search's
// spread floor was chosen on (seeds 101-102).
#include <prenav/geo/units.hpp>
#include <prenav/update/image_update.hpp>

#include <gtest/gtest.h>

#include "update/calibration.hpp"
#include "update/test_poses.hpp"
#include <cmath>
#include <cstdio>

using prenav::geo::kDegToRad;

namespace prenav::update {
namespace {

UpdateConfig config(SearchKind search) {
  UpdateConfig cfg;
  cfg.search = search;
  return cfg;
}

void print(const char* name, const testing::Calibration& c) {
  std::printf(
      "%s: mean chi2 %.2f over %d (%d failed); var(e/sigma) %.2f %.2f %.2f %.2f %.2f %.2f\n"
      "  rms %.4f %.4f %.4f m %.4f %.4f %.4f deg; prior rms %.4f %.4f %.4f m %.4f %.4f %.4f "
      "deg\n",
      name, c.mean_chi2, c.n, c.failed, c.var_normalised(0), c.var_normalised(1),
      c.var_normalised(2), c.var_normalised(3), c.var_normalised(4), c.var_normalised(5),
      c.rms_error(0), c.rms_error(1), c.rms_error(2), c.rms_error(3) / kDegToRad,
      c.rms_error(4) / kDegToRad, c.rms_error(5) / kDegToRad, c.rms_prior_error(0),
      c.rms_prior_error(1), c.rms_prior_error(2), c.rms_prior_error(3) / kDegToRad,
      c.rms_prior_error(4) / kDegToRad, c.rms_prior_error(5) / kDegToRad);
}

struct Case {
  const char* name;
  geo::RelativePose base;
  std::uint64_t seed;
};

// Pre-contact, contact, and between them 1 m to the right of the nozzle's line (a pose no
// calibration used).
std::vector<Case> cases() {
  return {{"pre-contact", testing::precontact_pose(), 301},
          {"contact", testing::contact_pose(), 302},
          {"between, 1 m right", testing::between_pose(), 303}};
}

// Accuracy: the same 13 central differences as the Gauss-Newton search's Jacobian at the same
// difference step, so on the same frames (same seed: same truths and predictions) its error
// is the same rasterisation error. Bound: the RMS of the 3-dof error norm over 30 draws has a
// relative standard deviation of about 1 / sqrt(2 * 90) = 7.5%; the ratio of two such RMS
// (taken as independent, which over-states the spread of the same frames) 10.6%; 3 of those:
// the sigma-point search's RMS at most 1.32x the Gauss-Newton search's, position and
// attitude. And it must use the frame: its RMS at most a third of the prediction's (the
// prior's 3 cm / 0.05 deg; the Gauss-Newton search's is a tenth of it).
TEST(SigmaPointSearch, TrackingErrorIsTheGaussNewtonSearchsOnTheSameFrames) {
  for (const Case& c : cases()) {
    const testing::Calibration sp =
        testing::calibrate(c.base, 30, c.seed, 0.0, config(SearchKind::kSigmaPoint));
    const testing::Calibration gn =
        testing::calibrate(c.base, 30, c.seed, 0.0, config(SearchKind::kGaussNewton));
    print(c.name, sp);
    print("  (gauss_newton)", gn);
    ASSERT_EQ(sp.n, 30) << c.name;  // tracking updates all converge
    ASSERT_EQ(gn.n, 30) << c.name;
    EXPECT_LE(sp.rms_error.head<3>().norm(), 1.32 * gn.rms_error.head<3>().norm()) << c.name;
    EXPECT_LE(sp.rms_error.tail<3>().norm(), 1.32 * gn.rms_error.tail<3>().norm()) << c.name;
    EXPECT_LE(sp.rms_error.head<3>().norm(), sp.rms_prior_error.head<3>().norm() / 3.0) << c.name;
    EXPECT_LE(sp.rms_error.tail<3>().norm(), sp.rms_prior_error.tail<3>().norm() / 3.0) << c.name;
  }
}

// R against that Monte Carlo: e^T R^-1 e ~ chi2(6), mean 6. Pooled over the 90 draws its mean
// has a standard deviation of sqrt(2 * 6 / 90) = 0.37: 3 of those either side of 6, [4.90,
// 7.10]. Each case alone within a factor 2 of 6 (its own 3-sigma band for 30 draws, +/- 1.9,
// plus the geometry's spread between poses, as in r_calibration_test). Before the search
// solved its full normal equations the means were 775 and 806 (separable quadratic, R from
// the axes' curvatures).
TEST(SigmaPointSearch, NormalisedErrorsHaveUnitVarianceOnAverage) {
  double pooled = 0.0;
  for (const Case& c : cases()) {
    const testing::Calibration sp =
        testing::calibrate(c.base, 30, c.seed + 100, 0.0, config(SearchKind::kSigmaPoint));
    print(c.name, sp);
    ASSERT_EQ(sp.n, 30) << c.name;
    EXPECT_GT(sp.mean_chi2, 3.0) << c.name;
    EXPECT_LT(sp.mean_chi2, 12.0) << c.name;
    pooled += sp.mean_chi2 / 3.0;
  }
  EXPECT_GT(pooled, 6.0 - 3.0 * 0.37);
  EXPECT_LT(pooled, 6.0 + 3.0 * 0.37);
}

}  // namespace
}  // namespace prenav::update
