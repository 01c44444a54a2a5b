#pragma once
// Pinhole camera intrinsics in the OpenCV convention: pixel (u, v) = (fx x/z + cx, fy y/z + cy)
// for a point (x, y, z) in the camera frame (x right, y down, z along the optical axis), with
// pixel centres at integer coordinates and (0, 0) the centre of the top-left pixel.
#include <Eigen/Core>

namespace prenav::io {
class ConfigNode;
}

namespace prenav::render {

struct CameraIntrinsics {
  double fx = 0.0, fy = 0.0;  // focal lengths (px)
  double cx = 0.0, cy = 0.0;  // principal point (px)
  int width = 0, height = 0;  // image size (px)

  /// Keys: fx_px, fy_px, cx_px, cy_px (numbers), width_px, height_px (integers). Everything
  /// must be positive; the principal point may lie anywhere (a cropped sensor).
  static CameraIntrinsics from_config(const io::ConfigNode& node);

  /// The same camera at 1/factor resolution: a pixel of the small image covers factor x
  /// factor pixels of the large one, so centres map as u' = (u + 0.5) / factor - 0.5.
  CameraIntrinsics downscaled(int factor) const;

  /// Pixel coordinates of a camera-frame point (z > 0).
  Eigen::Vector2d project(const Eigen::Vector3d& p_c) const {
    return {fx * p_c.x() / p_c.z() + cx, fy * p_c.y() / p_c.z() + cy};
  }
};

}  // namespace prenav::render
