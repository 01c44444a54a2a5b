#pragma once
// Shared set-up of the render tests: a small LWIR-like camera and tanker poses.
#include <prenav/geo/relative_pose.hpp>
#include <prenav/render/batch_renderer.hpp>

#include <Eigen/Geometry>

#include <random>
#include <string>
#include <vector>

namespace prenav::render::test {

inline std::string asset_sidecar() {
  return std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml";
}

inline RendererConfig small_config(int width = 320, int height = 256) {
  RendererConfig c;
  c.camera.fx = 350.0;
  c.camera.fy = 350.0;
  c.camera.cx = 0.5 * (width - 1) + 3.25;  // off-centre on purpose
  c.camera.cy = 0.5 * (height - 1) - 2.5;
  c.camera.width = width;
  c.camera.height = height;
  c.near_m = 1.0;
  c.far_m = 500.0;
  return c;
}

/// Camera looking along the lead's x axis from behind: camera x = lead y, camera y = lead z,
/// camera z = lead x; then the lead turned by `rpy_rad` about its own axes.
inline geo::Mat3 behind_view(const Eigen::Vector3d& rpy_rad = Eigen::Vector3d::Zero()) {
  geo::Mat3 C0;
  C0 << 0, 1, 0, 0, 0, 1, 1, 0, 0;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(rpy_rad.z(), Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(rpy_rad.y(), Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(rpy_rad.x(), Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  return C0 * R;
}

/// A pre-contact-like pose: the tanker ahead and above, seen from below and behind (lead
/// pitched 20 deg to the line of sight, so the belly and the wings' undersides show), its nose
/// 85 m and its tail 45 m down the optical axis.
inline geo::RelativePose nominal_pose() {
  return geo::RelativePose{geo::Vec3(0.5, -15.0, 85.0),
                           behind_view(Eigen::Vector3d(0.0, 0.35, 0.0))};
}

/// n poses scattered about the nominal (fixed seed): +-2 m across, +-3 m along the axis, +-4 deg.
inline std::vector<geo::RelativePose> scattered_poses(int n, std::uint64_t seed = 42) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<geo::RelativePose> poses;
  for (int k = 0; k < n; ++k) {
    const double d = 0.07;
    geo::RelativePose p = nominal_pose();
    p.s_c += geo::Vec3(2.0 * u(rng), 2.0 * u(rng), 3.0 * u(rng));
    p.C_L_c = behind_view(Eigen::Vector3d(d * u(rng), 0.35 + d * u(rng), d * u(rng)));
    poses.push_back(p);
  }
  return poses;
}

}  // namespace prenav::render::test
