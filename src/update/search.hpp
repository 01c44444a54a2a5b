#pragma once
// The image update's searches and what they share (private to src/update): the pivot
// coordinates, the perturbation pattern, the frame's feature image per level, the R of a
// finished search and its checks, and the search entry points, one file each:
//   thesis_search.cpp        section 3.2.2 as written
//   gauss_newton_search.cpp  Levenberg-Marquardt on the per-pixel residuals, coarse to fine
//   acquisition.cpp          silhouette pre-alignment and multi-start for a wide prior
//   sigma_point_search.cpp   section 5.2.2
//   image_update.cpp         ImageUpdater: the checks, the search chosen, the occlusion check
#include <prenav/geo/relative_pose.hpp>
#include <prenav/update/image_update.hpp>
#include <prenav/update/pose_renderer.hpp>
#include <prenav/vision/metrics.hpp>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <chrono>
#include <string>
#include <vector>

namespace prenav::update::detail {

constexpr int kDof = 6;
constexpr int kPatternTiles = 2 * kDof + 1;

using geo::Mat6;
using geo::RelativePose;
using geo::Vec6;

// The searches' coordinates: delta' = [ds'; dphi] with the rotation about a pivot of the lead
// (mid-fuselage by default) instead of the lead's origin at the nose tip. Rotating about the
// nose moves the whole airframe sideways, so a rotation and a translation look alike (a long
// valley); about the middle of the airframe they do not. The pivot p is fixed in the lead:
//   C' = exp(dphi x) C,  s' = s + ds' - (exp(dphi x) - I) C p.
// To first order delta = T delta' with T = [I (C p)x; 0 I] (geo::RelativePose coordinates).
struct Pivot {
  geo::Vec3 p_L = geo::Vec3::Zero();
  RelativePose plus(const RelativePose& x, const Vec6& d) const {
    const geo::Mat3 E = geo::exp_so3(d.tail<3>());
    return RelativePose{x.s_c + d.head<3>() - (E - geo::Mat3::Identity()) * x.C_L_c * p_L,
                        E * x.C_L_c};
  }
  Mat6 T(const RelativePose& x) const {
    Mat6 t = Mat6::Identity();
    t.block<3, 3>(0, 3) = geo::skew(x.C_L_c * p_L);
    return t;
  }
};

/// Tile 0 is the nominal; tiles 1 + 2k and 2 + 2k are the nominal moved by +/- column k.
/// With one_sided, tile 1 + k is the nominal moved by + column k (7 tiles).
std::vector<RelativePose> pattern(const Pivot& pivot, const RelativePose& x, const Mat6& columns,
                                  bool one_sided = false);

/// The frame area-averaged to a level's tile size, then into the metric's feature space.
vision::FeatureImage reference_feature(const cv::Mat& frame_gray, cv::Size size,
                                       const vision::MetricConfig& metric);

/// Whether a metric's feature images are normalised (zero mean, unit variance).
bool normalised(vision::Metric m);
/// For zero-mean unit-variance images a and b of n pixels, SSD = 2 n (1 - rho).
double correlation_of(double ssd, int n_pixels);
/// The area over which a blur of sigma_b pixels correlates white noise (R's inflation).
double correlation_area(double blur_sigma_px);

/// Wall time since construction.
class Clock {
 public:
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

/// r with a failure status and its reason.
UpdateResult failure(UpdateResult r, UpdateStatus status, std::string reason);
/// The status of an iteration whose nominal tile came back empty.
UpdateResult empty_nominal(UpdateResult r, const std::vector<double>& scores, bool first);
/// R brought from the pivot coordinates to geo::RelativePose's, the floor and the model
/// terms added, checked; the last step of every successful search.
UpdateResult finish(UpdateResult r, const RelativePose& pose, const Mat6& R_pivot,
                    const Pivot& pivot, const UpdateConfig& cfg, double t_s);

/// The direct search's lens maps, per renderer level (in the order of the levels): each
/// pinhole pixel's displacement by the calibrated distortion, D(u) - u in that level's
/// pixels (CV_32FC2; empty without distortion). An error of e times the distortion leaves
/// the undistorted frame displaced by e (D(u) - u): the consider sensitivity to it.
struct DirectMaps {
  std::vector<int> downscales;
  std::vector<cv::Mat> distortion_px;
};

/// A feature image as a row of pixels (the feature images are continuous CV_32F).
Eigen::Map<const Eigen::RowVectorXf> pixels(const cv::Mat& m);
/// Rows d(feature)/d(delta_k), one pixel per column.
using FeatureJacobian = Eigen::Matrix<float, kDof, Eigen::Dynamic>;
/// The difference Jacobian of a perturbation pattern's feature images f (pattern()'s order,
/// steps h per column): central differences, one-sided where a perturbed tile is empty, a
/// zero row when both are. J is resized to the tiles' pixel count.
void difference_jacobian(const std::vector<vision::FeatureImage>& f, bool one_sided, const Vec6& h,
                         FeatureJacobian& J);

/// What every search gets: the configuration, the prediction and its prior in the pivot
/// coordinates, the frame.
struct Context {
  const UpdateConfig& cfg;
  const RelativePose& prior;
  Pivot pivot;
  Mat6 P;  // the prior covariance in the pivot coordinates
  Mat6 L;  // lower Cholesky factor of P (3.22)
  const cv::Mat& frame_gray;
  double t_s;
  const DirectMaps* direct_maps = nullptr;
};

UpdateResult thesis_search(const Context& ctx, PoseRenderer& renderer, UpdateResult r);
UpdateResult gauss_newton_search(const Context& ctx, const std::vector<PoseRenderer*>& levels,
                                 UpdateResult r);
UpdateResult direct_search(const Context& ctx, const std::vector<PoseRenderer*>& levels,
                           UpdateResult r);
UpdateResult sigma_point_search(const Context& ctx, PoseRenderer& renderer, UpdateResult r);
/// The silhouette pre-alignment of an acquisition (GaussNewtonConfig::prealign_*).
RelativePose moment_prealign(const Context& ctx, PoseRenderer& renderer, UpdateResult* r);
/// Whether a prior is wide enough to need the acquisition machinery.
bool wide_prior(const GaussNewtonConfig& gn, const Mat6& P_pivot);
/// Gauss-Newton with the acquisition's multi-start: when the search from the prediction
/// fails or correlates poorly, again from the prior's sigma points (acquisition.cpp).
/// `search`: gauss_newton_search or direct_search.
using LevelSearch = UpdateResult (*)(const Context&, const std::vector<PoseRenderer*>&,
                                     UpdateResult);
UpdateResult gauss_newton_acquire(const Context& ctx, const std::vector<PoseRenderer*>& levels,
                                  UpdateResult r, LevelSearch search = &gauss_newton_search);
/// The first level a prior needs (GaussNewtonConfig::start_basin_fd_steps).
std::size_t gauss_newton_start_level(const GaussNewtonConfig& gn, const Mat6& P_pivot,
                                     const std::vector<PoseRenderer*>& levels);

}  // namespace prenav::update::detail
