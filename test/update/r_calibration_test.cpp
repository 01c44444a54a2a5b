// Calibration of the Gauss-Newton R: over many tracking updates the measurement error (the
// measured pose boxminus the pose the frame was rendered at) normalised by the reported R must
// have unit variance per degree of freedom, e^T R^-1 e ~ chi2(6), mean 6.
#include <prenav/geo/units.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/update/image_update.hpp>

#include <gtest/gtest.h>

#include "update/test_poses.hpp"
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>

using prenav::geo::kDegToRad;

namespace prenav::update {
namespace {

testing::TankerRig& rig() { return testing::tanker_rig(); }

geo::Vec6 draw(std::mt19937_64& rng, double sigma_m, double sigma_deg) {
  std::normal_distribution<double> n(0.0, 1.0);
  geo::Vec6 d;
  for (int k = 0; k < 3; ++k) d(k) = sigma_m * n(rng);
  for (int k = 3; k < 6; ++k) d(k) = sigma_deg * kDegToRad * n(rng);
  return d;
}

struct Calibration {
  double mean_chi2 = 0.0;
  geo::Vec6 var_normalised = geo::Vec6::Zero();  // per axis, of e_k / sqrt(R_kk)
  geo::Vec6 rms_error = geo::Vec6::Zero();
  int n = 0;
};

// n updates at poses scattered around `base` (0.3 m / 0.3 deg, so the rasterisation differs
// from one to the next), each predicted with an error drawn from the tracking prior it is
// given (3 cm / 0.05 deg, the sim's steady state order), fixed seed.
Calibration calibrate(const geo::RelativePose& base, int n, std::uint64_t seed,
                      double noise_fraction = 0.0, const UpdateConfig& cfg = UpdateConfig{}) {
  std::mt19937_64 rng(seed);
  ImageUpdater updater(cfg, rig().pyramid->levels());
  geo::Vec6 sigma_prior;
  sigma_prior << 0.03, 0.03, 0.03, 0.05 * kDegToRad, 0.05 * kDegToRad, 0.05 * kDegToRad;
  const geo::Mat6 P = sigma_prior.cwiseAbs2().asDiagonal();
  Calibration c;
  for (int i = 0; i < n; ++i) {
    const geo::RelativePose truth = base.boxplus(draw(rng, 0.3, 0.3));
    cv::Mat frame = testing::tanker_frame(truth);
    if (noise_fraction > 0.0) {  // unclipped Gaussian noise on a float copy
      cv::Mat f;
      frame.convertTo(f, CV_32F);
      std::normal_distribution<float> nz(0.0f, static_cast<float>(noise_fraction * 255.0));
      for (int row = 0; row < f.rows; ++row) {
        for (int col = 0; col < f.cols; ++col) f.at<float>(row, col) += nz(rng);
      }
      frame = f;
    }
    const geo::RelativePose predicted = truth.boxplus(draw(rng, 0.03, 0.05));
    const UpdateResult r = updater.update(predicted, P, frame);
    if (!r.ok()) continue;
    const geo::Vec6 e = r.measurement.pose.boxminus(truth);
    const geo::Mat6& R = r.measurement.R;
    c.mean_chi2 += e.dot(R.ldlt().solve(e));
    c.var_normalised += e.cwiseAbs2().cwiseQuotient(R.diagonal());
    c.rms_error += e.cwiseAbs2();
    ++c.n;
    if (std::getenv("PRENAV_RCAL_VERBOSE") != nullptr) {
      std::printf(
          "e/sig %6.2f %6.2f %6.2f %6.2f %6.2f %6.2f  sig %.4f %.4f %.4f m %.4f %.4f %.4f deg\n",
          e(0) / std::sqrt(R(0, 0)), e(1) / std::sqrt(R(1, 1)), e(2) / std::sqrt(R(2, 2)),
          e(3) / std::sqrt(R(3, 3)), e(4) / std::sqrt(R(4, 4)), e(5) / std::sqrt(R(5, 5)),
          std::sqrt(R(0, 0)), std::sqrt(R(1, 1)), std::sqrt(R(2, 2)),
          std::sqrt(R(3, 3)) / kDegToRad, std::sqrt(R(4, 4)) / kDegToRad,
          std::sqrt(R(5, 5)) / kDegToRad);
    }
  }
  c.mean_chi2 /= c.n;
  c.var_normalised /= c.n;
  c.rms_error = (c.rms_error / c.n).cwiseSqrt();
  return c;
}

// Four cases: pre-contact and contact, noise-free and with sensor noise of 2% of the range
// (where the residual term of R must carry it), 30 updates each. The calibration is of the
// pooled mean: for 120 chi2(6) draws it has a standard deviation sqrt(2 * 6 / 120) = 0.32, so
// 3 of those either side of 6: [5.05, 6.95]. Each case alone must be within a factor 2 of 6
// (its own 3-sigma band for 30 draws, +/- 1.9, plus the geometry's spread between the two
// positions: R follows J^T J, the rasterisation error does not exactly). Before the
// calibration the means were 1.87, 0.66, 1.92, 0.78.
TEST(RCalibration, NormalisedErrorsHaveUnitVarianceOnAverage) {
  double pooled = 0.0;
  for (int k = 0; k < 4; ++k) {
    const geo::RelativePose base =
        k % 2 == 0 ? testing::precontact_pose() : testing::contact_pose();
    const Calibration c = calibrate(base, 30, 7 + k, k >= 2 ? 0.02 : 0.0);
    ASSERT_GE(c.n, 27) << k;  // tracking updates all converge
    std::printf(
        "case %d (%s%s): mean chi2 %.2f over %d; var(e/sigma) %.2f %.2f %.2f %.2f %.2f "
        "%.2f; rms %.4f %.4f %.4f m %.4f %.4f %.4f deg\n",
        k, k % 2 == 0 ? "pre-contact" : "contact", k >= 2 ? ", noisy" : "", c.mean_chi2, c.n,
        c.var_normalised(0), c.var_normalised(1), c.var_normalised(2), c.var_normalised(3),
        c.var_normalised(4), c.var_normalised(5), c.rms_error(0), c.rms_error(1), c.rms_error(2),
        c.rms_error(3) / kDegToRad, c.rms_error(4) / kDegToRad, c.rms_error(5) / kDegToRad);
    EXPECT_GT(c.mean_chi2, 3.0) << k;
    EXPECT_LT(c.mean_chi2, 12.0) << k;
    pooled += c.mean_chi2 / 4.0;
  }
  EXPECT_GT(pooled, 6.0 - 3.0 * 0.32);
  EXPECT_LT(pooled, 6.0 + 3.0 * 0.32);
}

// The direct search's R, the same way: its residual sigma is in 8-bit levels of the blurred
// frame and its floor (DirectConfig::min_residual_sigma) the rasterisation's edge error of a
// noise-free match; sensor noise of 2 and 5 levels must be carried by the residual term.
// Five cases (pre-contact noise-free, 2 and 5 levels; contact noise-free and 5 levels), 30
// updates each: the same bands as above (pooled over 150 draws: sd sqrt(12 / 150) = 0.28).
TEST(RCalibration, DirectSearchNormalisedErrorsHaveUnitVarianceOnAverage) {
  UpdateConfig cfg;
  cfg.search = SearchKind::kDirect;
  const struct {
    bool contact;
    double noise_levels;
  } cases[] = {{false, 0.0}, {false, 2.0}, {false, 5.0}, {true, 0.0}, {true, 5.0}};
  double pooled = 0.0;
  int k = 0;
  for (const auto& cs : cases) {
    const geo::RelativePose base =
        cs.contact ? testing::contact_pose() : testing::precontact_pose();
    const Calibration c = calibrate(base, 30, 17 + k, cs.noise_levels / 255.0, cfg);
    ASSERT_GE(c.n, 27) << k;
    std::printf(
        "direct case %d (%s, noise %.0f): mean chi2 %.2f over %d; var(e/sigma) %.2f %.2f %.2f "
        "%.2f %.2f %.2f; rms %.4f %.4f %.4f m %.4f %.4f %.4f deg\n",
        k, cs.contact ? "contact" : "pre-contact", cs.noise_levels, c.mean_chi2, c.n,
        c.var_normalised(0), c.var_normalised(1), c.var_normalised(2), c.var_normalised(3),
        c.var_normalised(4), c.var_normalised(5), c.rms_error(0), c.rms_error(1), c.rms_error(2),
        c.rms_error(3) / kDegToRad, c.rms_error(4) / kDegToRad, c.rms_error(5) / kDegToRad);
    EXPECT_GT(c.mean_chi2, 3.0) << k;
    EXPECT_LT(c.mean_chi2, 12.0) << k;
    pooled += c.mean_chi2 / 5.0;
    ++k;
  }
  EXPECT_GT(pooled, 6.0 - 3.0 * 0.28);
  EXPECT_LT(pooled, 6.0 + 3.0 * 0.28);
}

}  // namespace
}  // namespace prenav::update
