#include <prenav/update/image_update.hpp>
#include <prenav/vision/occlusion.hpp>
#include <prenav/vision/undistort.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "search.hpp"
#include <cmath>
#include <stdexcept>

namespace prenav::update {

using detail::Context;
using detail::failure;
using detail::kPatternTiles;
using detail::Mat6;
using detail::Pivot;
using detail::RelativePose;

// ---- the updater -----------------------------------------------------------------------

ImageUpdater::ImageUpdater(UpdateConfig config, std::vector<PoseRenderer*> renderers)
    : config_(std::move(config)), renderers_(std::move(renderers)) {
  if (config_.gauss_newton.max_iterations.size() != config_.gauss_newton.downscales.size() ||
      config_.gauss_newton.blur_sigma_px.size() != config_.gauss_newton.downscales.size()) {
    throw std::invalid_argument(
        "ImageUpdater: one max_iterations and one blur_sigma_px per Gauss-Newton level");
  }
  int finest = 1 << 30;
  for (PoseRenderer* r : renderers_) {
    if (r == nullptr) throw std::invalid_argument("ImageUpdater: null renderer");
    if (r->max_tiles() < kPatternTiles) {
      throw std::invalid_argument("ImageUpdater: a renderer holds fewer than 13 tiles");
    }
    if (r->downscale() < finest) {
      finest = r->downscale();
      frame_size_ = cv::Size(r->tile_size().width * finest, r->tile_size().height * finest);
    }
  }
  for (int d : config_.required_downscales()) level(d);  // throws when missing
  if (!config_.rotation_pivot_L_m) {
    for (PoseRenderer* r : renderers_) {
      if (const auto p = r->model_rotation_pivot_L_m()) config_.rotation_pivot_L_m = p;
    }
    if (!config_.rotation_pivot_L_m) {
      throw std::invalid_argument(
          "ImageUpdater: no rotation_pivot_L_m in the config, and the renderers' model has none");
    }
  }
  if (config_.search == SearchKind::kDirect) {
    auto maps = std::make_shared<detail::DirectMaps>();
    for (int d : config_.gauss_newton.downscales) {
      PoseRenderer& r = level(d);
      if (!r.has_geometry()) {
        throw std::invalid_argument(
            "ImageUpdater: the direct search needs renderers with geometry outputs "
            "(RendererConfig::geometry_outputs, UpdateConfig::needs_geometry())");
      }
      const render::CameraIntrinsics cam = r.tile_camera();
      cv::Mat disp;
      if (cam.distorted()) {
        disp = vision::distorted_positions(cam);
        for (int y = 0; y < disp.rows; ++y) {
          auto* row = disp.ptr<cv::Vec2f>(y);
          for (int x = 0; x < disp.cols; ++x) {
            row[x][0] -= static_cast<float>(x);
            row[x][1] -= static_cast<float>(y);
          }
        }
      }
      maps->downscales.push_back(d);
      maps->distortion_px.push_back(disp);
    }
    direct_maps_ = std::move(maps);
  }
}

PoseRenderer& ImageUpdater::level(int downscale) const {
  for (PoseRenderer* r : renderers_) {
    if (r->downscale() == downscale) return *r;
  }
  throw std::invalid_argument("ImageUpdater: no renderer with downscale " +
                              std::to_string(downscale));
}

namespace {

// The occlusion check (vision/occlusion.hpp) of a successful search's pose, on the finest
// level the search used.
UpdateResult check_occlusion(const Context& ctx, PoseRenderer& renderer, double blur_sigma_px,
                             UpdateResult r) {
  const std::vector<cv::Mat> tiles = renderer.render({r.measurement.pose});
  ++r.render_calls;
  ++r.tiles_rendered;
  cv::Mat frame = ctx.frame_gray;
  if (frame.size() != renderer.tile_size()) {
    cv::resize(ctx.frame_gray, frame, renderer.tile_size(), 0, 0, cv::INTER_AREA);
  }
  const vision::UnexplainedRegion u = vision::unexplained_region(
      frame, tiles.front(), ctx.cfg.occlusion, blur_sigma_px, renderer.downscale());
  r.unexplained_fraction = u.fraction;
  if (vision::occluded(u, ctx.cfg.occlusion)) {
    return failure(std::move(r), UpdateStatus::kOccluded,
                   "the best render leaves " + std::to_string(u.area_px) + " px unexplained (" +
                       std::to_string(100.0 * u.fraction) +
                       "% of the tanker's silhouette > max_fraction " +
                       std::to_string(100.0 * ctx.cfg.occlusion.max_fraction) +
                       "%): an occluder or glare in the view");
  }
  return r;
}

}  // namespace

UpdateResult ImageUpdater::update(const geo::RelativePose& predicted, const geo::Mat6& covariance,
                                  const cv::Mat& frame, double t_s) {
  const detail::Clock clock;
  UpdateResult r;
  r.measurement.t_s = t_s;
  auto done = [&](UpdateResult res) {
    res.latency_s = clock.seconds();
    return res;
  };
  if (frame.empty()) {
    return done(failure(std::move(r), UpdateStatus::kInvalidFrame, "the camera frame is empty"));
  }
  if (frame.size() != frame_size_) {
    return done(failure(std::move(r), UpdateStatus::kInvalidFrame,
                        "the camera frame is " + std::to_string(frame.cols) + "x" +
                            std::to_string(frame.rows) + ", the renderers expect " +
                            std::to_string(frame_size_.width) + "x" +
                            std::to_string(frame_size_.height)));
  }
  const Pivot pivot{*config_.rotation_pivot_L_m};
  Mat6 T_inv = pivot.T(predicted);
  T_inv.block<3, 3>(0, 3) *= -1.0;
  Mat6 P = T_inv * covariance * T_inv.transpose();
  P = 0.5 * (P + P.transpose()).eval();
  Eigen::LLT<Mat6> llt(P);
  if (!covariance.allFinite() || llt.info() != Eigen::Success) {
    return done(failure(std::move(r), UpdateStatus::kCovarianceNotPd,
                        "the predicted relative-pose covariance is not positive definite "
                        "(no Cholesky factor, 3.22)"));
  }
  cv::Mat gray;
  try {
    gray = vision::to_gray_float(frame);
  } catch (const std::invalid_argument& e) {
    return done(failure(std::move(r), UpdateStatus::kInvalidFrame, e.what()));
  }
  cv::Scalar mean, stddev;
  cv::meanStdDev(gray, mean, stddev);
  if (!(stddev[0] >= config_.min_frame_stddev)) {
    return done(failure(std::move(r), UpdateStatus::kNoTarget,
                        "the camera frame is featureless (intensity std " +
                            std::to_string(stddev[0]) + " < min_frame_stddev " +
                            std::to_string(config_.min_frame_stddev) + "): no tanker in view"));
  }
  const Context ctx{config_, predicted, pivot, P, llt.matrixL(), gray, t_s, direct_maps_.get()};
  // Each search leaves its result, the finest renderer it used and that level's blur, for
  // the occlusion check below.
  UpdateResult res;
  PoseRenderer* finest = nullptr;
  double blur_sigma_px = config_.metric.blur_sigma_px;
  switch (config_.search) {
    case SearchKind::kThesis:
      finest = &level(config_.thesis.downscale);
      res = detail::thesis_search(ctx, *finest, std::move(r));
      break;
    case SearchKind::kGaussNewton: {
      std::vector<PoseRenderer*> levels;
      for (int d : config_.gauss_newton.downscales) levels.push_back(&level(d));
      finest = levels.back();
      blur_sigma_px = config_.gauss_newton.blur_sigma_px.back();
      res = detail::gauss_newton_acquire(ctx, levels, std::move(r));
      break;
    }
    case SearchKind::kDirect: {
      // Its own occlusion check, on the fitted model (direct_search.cpp).
      std::vector<PoseRenderer*> levels;
      for (int d : config_.gauss_newton.downscales) levels.push_back(&level(d));
      res = detail::gauss_newton_acquire(ctx, levels, std::move(r), &detail::direct_search);
      break;
    }
    case SearchKind::kSigmaPoint:
      finest = &level(config_.sigma_point.downscale);
      res = detail::sigma_point_search(ctx, *finest, std::move(r));
      break;
  }
  if (res.ok() && config_.occlusion.enabled && finest != nullptr) {
    res = check_occlusion(ctx, *finest, blur_sigma_px, std::move(res));
  }
  return done(std::move(res));
}

}  // namespace prenav::update
