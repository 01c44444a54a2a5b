#pragma once
// Pinhole camera intrinsics in the OpenCV convention: pixel (u, v) = (fx x/z + cx, fy y/z + cy)
// for a point (x, y, z) in the camera frame (x right, y down, z along the optical axis), with
// pixel centres at integer coordinates and (0, 0) the centre of the top-left pixel.
#include <prenav/io/enum_names.hpp>

#include <Eigen/Core>

#include <array>
#include <optional>
#include <string>

namespace prenav::io {
class ConfigNode;
}

namespace prenav::render {

/// Lens distortion models, as Kalibr and the EuRoC datasets write them: radtan (OpenCV's
/// k1, k2, p1, p2) and equidistant (the fisheye model's k1..k4).
enum class DistortionModel { kNone, kRadTan, kEquidistant };
inline constexpr io::EnumName<DistortionModel> kDistortionModelNames[] = {
    {DistortionModel::kNone, "none"},
    {DistortionModel::kRadTan, "radtan"},
    {DistortionModel::kEquidistant, "equidistant"}};
/// The model of a name: radtan also as "radial-tangential" and "pinhole-radtan", equidistant
/// as "equi" and "fisheye"; empty when unknown.
std::optional<DistortionModel> distortion_model_of(const std::string& name);

struct CameraIntrinsics {
  double fx = 0.0, fy = 0.0;  // focal lengths (px)
  double cx = 0.0, cy = 0.0;  // principal point (px)
  int width = 0, height = 0;  // image size (px)
  // The lens: frames arrive distorted; the renderer draws the pinhole image of the same
  // fx, fy, cx, cy, which the image update compares with the undistorted frame.
  DistortionModel distortion = DistortionModel::kNone;
  std::array<double, 4> distortion_coefficients{0.0, 0.0, 0.0, 0.0};

  /// Keys: fx_px, fy_px, cx_px, cy_px (numbers), width_px, height_px (integers), and
  /// optionally distortion_model (none | radtan | equidistant) with distortion_coefficients
  /// [4 numbers]. Everything must be positive; the principal point may lie anywhere (a
  /// cropped sensor).
  static CameraIntrinsics from_config(const io::ConfigNode& node);
  bool distorted() const {
    return distortion != DistortionModel::kNone &&
           (distortion_coefficients[0] != 0.0 || distortion_coefficients[1] != 0.0 ||
            distortion_coefficients[2] != 0.0 || distortion_coefficients[3] != 0.0);
  }

  /// The same camera at 1/factor resolution: a pixel of the small image covers factor x
  /// factor pixels of the large one, so centres map as u' = (u + 0.5) / factor - 0.5.
  CameraIntrinsics downscaled(int factor) const;

  /// Pixel coordinates of a camera-frame point (z > 0).
  Eigen::Vector2d project(const Eigen::Vector3d& p_c) const {
    return {fx * p_c.x() / p_c.z() + cx, fy * p_c.y() / p_c.z() + cy};
  }
};

}  // namespace prenav::render
