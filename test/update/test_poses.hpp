#pragma once
// Test geometry for the image update: the wing camera at pre-contact and contact behind a
// KC-135R-like tanker, as RelativePose values, and the 320x256 test camera.
#include <prenav/dynamics/formation.hpp>
#include <prenav/geo/relative_pose.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/render/camera.hpp>
#include <prenav/render/model.hpp>
#include <prenav/update/pose_renderer.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

using prenav::geo::kDegToRad;

namespace prenav::update::testing {

/// The relative pose seen by a camera at p_cam_L (lead frame) whose boresight is the lead's x
/// axis pitched up by pitch_up_rad (the wing holds the lead's attitude; the thesis's camera
/// is mounted +28 deg, section 2.10).
inline geo::RelativePose camera_pose(const geo::Vec3& p_cam_L,
                                     double pitch_up_rad = 28 * kDegToRad) {
  const double c = std::cos(pitch_up_rad), s = std::sin(pitch_up_rad);
  const geo::Vec3 z_c(c, 0.0, -s);       // boresight: forward and up (lead z is down)
  const geo::Vec3 x_c(0.0, 1.0, 0.0);    // image right = lead right
  const geo::Vec3 y_c = z_c.cross(x_c);  // image down
  geo::Mat3 C_c_L;
  C_c_L.col(0) = x_c;
  C_c_L.col(1) = y_c;
  C_c_L.col(2) = z_c;
  geo::RelativePose pose;
  pose.C_L_c = C_c_L.transpose();
  pose.s_c = pose.C_L_c * (-p_cam_L);  // the lead's origin relative to the camera, in c
  return pose;
}

/// The boom nozzle of the formation geometry (about (-40.4, 0, 7.8) m in L).
inline geo::Vec3 nozzle_L_m() { return dynamics::FormationGeometry{}.nozzle_L_m(); }

/// Pre-contact: the camera 20 m behind and 6 m below the nozzle; contact 5 m closer, 3 m
/// higher.
inline geo::RelativePose precontact_pose() {
  return camera_pose(nozzle_L_m() + geo::Vec3(-20.0, 0.0, 6.0));
}
inline geo::RelativePose contact_pose() {
  return camera_pose(nozzle_L_m() + geo::Vec3(-15.0, 0.0, 3.0));
}

/// Between the two, 1 m to the right of the nozzle's line: a pose no calibration used.
inline geo::RelativePose between_pose() {
  return camera_pose(nozzle_L_m() + geo::Vec3(-17.5, 1.0, 4.5));
}

/// 320x256, fx = fy = 300 px: 56 deg horizontal, 46 deg vertical field of view.
inline render::CameraIntrinsics test_camera() {
  render::CameraIntrinsics c;
  c.fx = c.fy = 300.0;
  c.cx = 159.5;
  c.cy = 127.5;
  c.width = 320;
  c.height = 256;
  return c;
}

/// The 2 m / 2 deg prediction error of issue 5's tests, signs mixed.
inline geo::Vec6 test_offset() {
  geo::Vec6 d;
  d << 2.0, -2.0, 2.0, 2.0 * kDegToRad, -2.0 * kDegToRad, 2.0 * kDegToRad;
  return d;
}

/// The shipped tanker on the test camera, as a 1/2/4 renderer pyramid; made once per test
/// process (an EGL context and the mesh upload are the slow part) and never torn down.
struct TankerRig {
  render::Mesh mesh;
  std::unique_ptr<RendererPyramid> pyramid;
};

inline TankerRig& tanker_rig() {
  static TankerRig* r = [] {
    auto* rig = new TankerRig;
    rig->mesh = render::load_model(std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml");
    render::RendererConfig config;
    config.camera = test_camera();
    config.near_m = 1.0;
    config.far_m = 500.0;
    config.geometry_outputs = true;  // the direct search's (the others ignore them)
    rig->pyramid =
        std::make_unique<RendererPyramid>(config, rig->mesh, std::vector<int>{1, 2, 4, 8});
    return rig;
  }();
  return *r;
}

/// The full-resolution frame of the rig at `truth` (a copy: tiles are views into the atlas).
inline cv::Mat tanker_frame(const geo::RelativePose& truth) {
  return tanker_rig().pyramid->levels()[0]->render({truth})[0].clone();
}

/// A diagonal pose covariance: sigma_m on each position axis, sigma_deg on each rotation.
inline geo::Mat6 diagonal_pose_covariance(double sigma_m, double sigma_deg) {
  geo::Vec6 s;
  s << sigma_m, sigma_m, sigma_m, sigma_deg * kDegToRad, sigma_deg * kDegToRad,
      sigma_deg * kDegToRad;
  return s.cwiseAbs2().asDiagonal();
}

/// Whether a measurement of a same-model frame is as good as such a match is: e^T R^-1 e below
/// chi2(6)'s 99.9% quantile, 22.46 (R validated in r_calibration_test), and the error within
/// what the rasterisation leaves: the largest per-axis RMS of a same-model tracking match
/// measured there, 4.2 mm and 0.008 deg, times sqrt(chi2(3)'s 99.9% quantile) = 4.03 for the
/// norm of three axes: 17 mm and 0.032 deg. (Issue 5 asked for 5 cm / 0.1 deg: ten times that.)
inline ::testing::AssertionResult same_model_match(const geo::Vec6& e, const geo::Mat6& R) {
  const double chi2 = e.dot(R.ldlt().solve(e));
  const double pos_m = e.head<3>().norm(), att_deg = e.tail<3>().norm() / kDegToRad;
  if (chi2 < 22.46 && pos_m < 0.017 && att_deg < 0.032) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "error " << pos_m << " m, " << att_deg << " deg, e^T R^-1 e " << chi2
         << " (bounds 0.017 m, 0.032 deg, 22.46)";
}

}  // namespace prenav::update::testing
