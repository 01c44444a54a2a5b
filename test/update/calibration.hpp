#pragma once
// The Monte Carlo of an image update's own error: tracking updates at poses scattered around a
// base pose, each from a prediction drawn from the prior it is given; the error (the measured
// pose boxminus the pose the frame was rendered at) normalised by the reported R. Shared by
// r_calibration_test (the Gauss-Newton and direct searches) and sigma_point_search_test.
#include <prenav/geo/units.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/update/image_update.hpp>

#include "update/test_poses.hpp"
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

namespace prenav::update::testing {

inline geo::Vec6 draw(std::mt19937_64& rng, double sigma_m, double sigma_deg) {
  std::normal_distribution<double> n(0.0, 1.0);
  geo::Vec6 d;
  for (int k = 0; k < 3; ++k) d(k) = sigma_m * n(rng);
  for (int k = 3; k < 6; ++k) d(k) = sigma_deg * geo::kDegToRad * n(rng);
  return d;
}

struct Calibration {
  double mean_chi2 = 0.0;
  geo::Vec6 var_normalised = geo::Vec6::Zero();  // per axis, of e_k / sqrt(R_kk)
  geo::Vec6 rms_error = geo::Vec6::Zero();
  geo::Vec6 rms_prior_error = geo::Vec6::Zero();  // of the predictions, for comparison
  int failed = 0;
  int n = 0;
};

// n updates at poses scattered around `base` (0.3 m / 0.3 deg, so the rasterisation differs
// from one to the next), each predicted with an error drawn from the tracking prior it is
// given (3 cm / 0.05 deg, the sim's steady state order), fixed seed.
inline Calibration calibrate(const geo::RelativePose& base, int n, std::uint64_t seed,
                             double noise_fraction = 0.0,
                             const UpdateConfig& cfg = UpdateConfig{}) {
  std::mt19937_64 rng(seed);
  ImageUpdater updater(cfg, tanker_rig().pyramid->levels());
  geo::Vec6 sigma_prior;
  sigma_prior << 0.03, 0.03, 0.03, 0.05 * geo::kDegToRad, 0.05 * geo::kDegToRad,
      0.05 * geo::kDegToRad;
  const geo::Mat6 P = sigma_prior.cwiseAbs2().asDiagonal();
  Calibration c;
  for (int i = 0; i < n; ++i) {
    const geo::RelativePose truth = base.boxplus(draw(rng, 0.3, 0.3));
    cv::Mat frame = tanker_frame(truth);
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
    if (!r.ok()) {
      ++c.failed;
      continue;
    }
    c.rms_prior_error += predicted.boxminus(truth).cwiseAbs2();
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
          std::sqrt(R(3, 3)) / geo::kDegToRad, std::sqrt(R(4, 4)) / geo::kDegToRad,
          std::sqrt(R(5, 5)) / geo::kDegToRad);
    }
  }
  c.mean_chi2 /= c.n;
  c.var_normalised /= c.n;
  c.rms_error = (c.rms_error / c.n).cwiseSqrt();
  c.rms_prior_error = (c.rms_prior_error / c.n).cwiseSqrt();
  return c;
}

}  // namespace prenav::update::testing
