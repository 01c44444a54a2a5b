#include "search.hpp"

#include <prenav/geo/units.hpp>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace prenav::update::detail {

std::vector<RelativePose> pattern(const Pivot& pivot, const RelativePose& x, const Mat6& columns,
                                  bool one_sided) {
  std::vector<RelativePose> poses;
  poses.reserve(kPatternTiles);
  poses.push_back(x);
  for (int k = 0; k < kDof; ++k) {
    poses.push_back(pivot.plus(x, columns.col(k)));
    if (!one_sided) poses.push_back(pivot.plus(x, -columns.col(k)));
  }
  return poses;
}

Eigen::Map<const Eigen::RowVectorXf> pixels(const cv::Mat& m) {
  if (!m.isContinuous() || m.type() != CV_32F) {
    throw std::logic_error("search: feature images must be continuous CV_32F");
  }
  return {m.ptr<float>(), static_cast<Eigen::Index>(m.total())};
}

void difference_jacobian(const std::vector<vision::FeatureImage>& f, bool one_sided, const Vec6& h,
                         FeatureJacobian& J) {
  const auto f0 = pixels(f[0].data);
  J.resize(kDof, f0.size());
  for (int k = 0; k < kDof; ++k) {
    const vision::FeatureImage& fp = one_sided ? f[1 + k] : f[1 + 2 * k];
    const vision::FeatureImage& fm = one_sided ? f[0] : f[2 + 2 * k];
    const auto hk = static_cast<float>(h(k));
    if (one_sided) {
      if (fp.empty) {
        J.row(k).setZero();
      } else {
        J.row(k) = (pixels(fp.data) - f0) * (1.0f / hk);
      }
    } else if (!fp.empty && !fm.empty) {
      J.row(k) = (pixels(fp.data) - pixels(fm.data)) * (0.5f / hk);
    } else if (!fp.empty) {
      J.row(k) = (pixels(fp.data) - f0) * (1.0f / hk);
    } else if (!fm.empty) {
      J.row(k) = (f0 - pixels(fm.data)) * (1.0f / hk);
    } else {
      J.row(k).setZero();
    }
  }
}

// The frame area-averaged to a level's tile size, then into the metric's feature space.
vision::FeatureImage reference_feature(const cv::Mat& frame_gray, cv::Size size,
                                       const vision::MetricConfig& metric) {
  if (frame_gray.size() == size) return vision::make_feature(frame_gray, metric);
  cv::Mat small;
  cv::resize(frame_gray, small, size, 0, 0, cv::INTER_AREA);
  return vision::make_feature(small, metric);
}

bool normalised(vision::Metric m) { return m != vision::Metric::kGradientThreshold; }

// For zero-mean unit-variance images a and b of n pixels, SSD = 2 n (1 - rho).
double correlation_of(double ssd, int n_pixels) { return 1.0 - ssd / (2.0 * n_pixels); }

// A white-noise residual blurred by a Gaussian of sigma_b pixels is correlated over an area
// of 4 pi sigma_b^2 pixels (the sum of its autocorrelation over all lags): the least-squares
// covariance sigma^2 (J^T J)^-1 must be inflated by it.
double correlation_area(double blur_sigma_px) {
  return std::max(1.0, 4.0 * geo::kPi * blur_sigma_px * blur_sigma_px);
}

UpdateResult failure(UpdateResult r, UpdateStatus status, std::string reason) {
  r.status = status;
  r.reason = std::move(reason);
  return r;
}

// The status of an iteration whose nominal tile came back empty.
UpdateResult empty_nominal(UpdateResult r, const std::vector<double>& scores, bool first) {
  const bool all_empty =
      std::all_of(scores.begin(), scores.end(), [](double s) { return std::isinf(s); });
  if (first && all_empty) {
    return failure(std::move(r), UpdateStatus::kAllTilesEmpty,
                   "the tanker is outside every rendered tile at the predicted pose");
  }
  if (first) {
    return failure(std::move(r), UpdateStatus::kAllTilesEmpty,
                   "the tanker is outside the nominal tile at the predicted pose");
  }
  return failure(std::move(r), UpdateStatus::kLostTarget,
                 "the search moved the tanker out of the rendered view");
}

// Brings R from the pivot coordinates to geo::RelativePose's, adds the floor and checks it;
// the last step of every successful search.
UpdateResult finish(UpdateResult r, const RelativePose& pose, const Mat6& R_pivot,
                    const Pivot& pivot, const UpdateConfig& cfg, double t_s) {
  const Mat6 T = pivot.T(pose);
  Mat6 R = T * R_pivot * T.transpose();
  R = 0.5 * (R + R.transpose()).eval();
  R.diagonal() += cfg.r_floor_sigma.cwiseAbs2();
  R.block<3, 3>(0, 0) +=
      cfg.model_scale_sigma * cfg.model_scale_sigma * pose.s_c * pose.s_c.transpose();
  R.diagonal().tail<3>().array() += cfg.model_attitude_sigma * cfg.model_attitude_sigma;
  Eigen::LLT<Mat6> llt(R);
  if (!R.allFinite() || llt.info() != Eigen::Success) {
    return failure(std::move(r), UpdateStatus::kUnobservable,
                   "the final information matrix is singular: the frame does not constrain "
                   "every degree of freedom");
  }
  if (std::isfinite(r.correlation) && r.correlation < cfg.min_correlation) {
    std::string why = "the best render matches the frame with correlation " +
                      std::to_string(r.correlation) + " < min_correlation " +
                      std::to_string(cfg.min_correlation) + ": no tanker where predicted";
    return failure(std::move(r), UpdateStatus::kNoTarget, std::move(why));
  }
  r.status = UpdateStatus::kOk;
  r.measurement.t_s = t_s;
  r.measurement.pose = pose;
  r.measurement.R = R;
  return r;
}

}  // namespace prenav::update::detail
