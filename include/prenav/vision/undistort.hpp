#pragma once
// Frames through a real lens arrive distorted; the renderer draws the ideal pinhole. An
// Undistorter remaps each frame into the pinhole image of the same intrinsics (the calibrated
// lens model of render::CameraIntrinsics: radtan or equidistant), with maps built once: no
// allocation per frame after the first.
#include <prenav/render/camera.hpp>

#include <opencv2/core.hpp>

#include <vector>

namespace prenav::vision {

class Undistorter {
 public:
  /// Maps for `camera` (none needed, and none built, for a camera without distortion).
  explicit Undistorter(const render::CameraIntrinsics& camera);
  /// The undistorted frame: `frame` itself without distortion, else a view of this object's
  /// buffer (valid until the next call). Pixels the lens did not see replicate the border.
  const cv::Mat& apply(const cv::Mat& frame);
  bool active() const { return !map1_.empty(); }

 private:
  cv::Mat map1_, map2_, out_, passthrough_;
};

/// Where the lens puts the pinhole image's pixels: for each pixel of the pinhole image of
/// `camera`, its position in the distorted frame (what Undistorter samples), CV_32FC2.
cv::Mat distorted_positions(const render::CameraIntrinsics& camera);

/// The normalised image coordinates (x/z, y/z of the ray) that `camera`'s lens brings to each
/// of the pixels `px`: the lens inverted, iterated to convergence (the true lens is exactly its
/// model; OpenCV's default 5 iterations leave up to 0.3 px near the corners of a 320 px frame).
std::vector<cv::Point2d> normalised_rays(const render::CameraIntrinsics& camera,
                                         const std::vector<cv::Point2d>& px);

/// The inverse: for each pixel of the distorted frame of `camera`, the position in its pinhole
/// image that the lens brings there, CV_32FC2. cv::remap(pinhole, out, it, cv::noArray(), ...)
/// draws the frame the camera takes from a pinhole render of the same intrinsics.
cv::Mat pinhole_positions(const render::CameraIntrinsics& camera);

}  // namespace prenav::vision
