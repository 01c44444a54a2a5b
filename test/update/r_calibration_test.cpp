// Calibration of the Gauss-Newton R: over many tracking updates the measurement error (the
// measured pose boxminus the pose the frame was rendered at) normalised by the reported R must
// have unit variance per degree of freedom, e^T R^-1 e ~ chi2(6), mean 6.
#include <prenav/geo/units.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/update/image_update.hpp>

#include <gtest/gtest.h>

#include "update/calibration.hpp"
#include "update/test_poses.hpp"
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <vector>

using prenav::geo::kDegToRad;

namespace prenav::update {
namespace {

using testing::calibrate;
using testing::Calibration;

// Validation, not calibration. The Gauss-Newton search's floors (GaussNewtonConfig::
// min_residual_sigma, UpdateConfig::r_floor_sigma) were calibrated on four cases, 30 updates
// each around precontact_pose() and contact_pose(), noise-free and with 2% noise, seeds 7-10
// (pooled mean 6.23; before, 1.87, 0.66, 1.92, 0.78); the direct search's
// (DirectConfig::min_residual_sigma) on five, seeds 17-21. These tests draw other seeds, so
// other truths and predictions, and add between_pose(), which no calibration saw.
struct Case {
  geo::RelativePose base;
  const char* name;
  double noise_levels;  // 8-bit levels of unclipped Gaussian sensor noise
};

// The pooled mean of n chi2(6) draws has a standard deviation sqrt(2 * 6 / n): it must lie
// within 3 of those of 6. Each case alone (30 draws) within a factor 2 of 6: its own 3-sigma
// band, +/- 1.9, plus the geometry's spread between poses (R follows J^T J, the
// rasterisation error does not exactly).
void expect_unit_variance(const char* search, const std::vector<Case>& cases, std::uint64_t seed,
                          const UpdateConfig& cfg) {
  double pooled = 0.0;
  for (const Case& cs : cases) {
    const Calibration c = calibrate(cs.base, 30, seed++, cs.noise_levels / 255.0, cfg);
    ASSERT_GE(c.n, 27) << cs.name;  // tracking updates all converge
    std::printf(
        "%s, %s, noise %.1f: mean chi2 %.2f over %d; var(e/sigma) %.2f %.2f %.2f %.2f %.2f "
        "%.2f; rms %.4f %.4f %.4f m %.4f %.4f %.4f deg\n",
        search, cs.name, cs.noise_levels, c.mean_chi2, c.n, c.var_normalised(0),
        c.var_normalised(1), c.var_normalised(2), c.var_normalised(3), c.var_normalised(4),
        c.var_normalised(5), c.rms_error(0), c.rms_error(1), c.rms_error(2),
        c.rms_error(3) / kDegToRad, c.rms_error(4) / kDegToRad, c.rms_error(5) / kDegToRad);
    EXPECT_GT(c.mean_chi2, 3.0) << cs.name;
    EXPECT_LT(c.mean_chi2, 12.0) << cs.name;
    pooled += c.mean_chi2 / static_cast<double>(cases.size());
  }
  const double sd = std::sqrt(12.0 / (30.0 * static_cast<double>(cases.size())));
  EXPECT_GT(pooled, 6.0 - 3.0 * sd);
  EXPECT_LT(pooled, 6.0 + 3.0 * sd);
}

// Six cases: three poses, noise-free and with sensor noise of 2% of the range (5.1 levels,
// where the residual term of R must carry it).
TEST(RCalibration, NormalisedErrorsHaveUnitVarianceOnAverage) {
  const double noisy = 0.02 * 255.0;
  expect_unit_variance("gauss_newton",
                       {{testing::precontact_pose(), "pre-contact", 0.0},
                        {testing::contact_pose(), "contact", 0.0},
                        {testing::between_pose(), "between", 0.0},
                        {testing::precontact_pose(), "pre-contact", noisy},
                        {testing::contact_pose(), "contact", noisy},
                        {testing::between_pose(), "between", noisy}},
                       507, UpdateConfig{});
}

// The direct search's R, the same way: its residual sigma is in 8-bit levels of the blurred
// frame and its floor the rasterisation's edge error of a noise-free match; sensor noise of 2
// and 5 levels must be carried by the residual term.
TEST(RCalibration, DirectSearchNormalisedErrorsHaveUnitVarianceOnAverage) {
  UpdateConfig cfg;
  cfg.search = SearchKind::kDirect;
  expect_unit_variance("direct",
                       {{testing::precontact_pose(), "pre-contact", 0.0},
                        {testing::precontact_pose(), "pre-contact", 2.0},
                        {testing::contact_pose(), "contact", 0.0},
                        {testing::contact_pose(), "contact", 5.0},
                        {testing::between_pose(), "between", 0.0},
                        {testing::between_pose(), "between", 5.0}},
                       527, cfg);
}

}  // namespace
}  // namespace prenav::update
