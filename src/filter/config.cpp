#include <prenav/filter/config.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/io/config.hpp>

#include <fmt/format.h>

#include <filesystem>
#include <stdexcept>
#include <string>

using prenav::geo::kDegToRad;

namespace prenav::filter {

namespace {}  // namespace

Mat24 FilterConfig::initial_covariance() const {
  const InitialUncertainty& u = initial;
  const Vec3 pos = Vec3::Constant(u.position_m * u.position_m);
  const Vec3 vel = Vec3::Constant(u.velocity_m_per_s * u.velocity_m_per_s);
  const Vec3 att(u.roll_pitch_rad * u.roll_pitch_rad, u.roll_pitch_rad * u.roll_pitch_rad,
                 u.heading_rad * u.heading_rad);
  const double sa = imu.accel_bias_sigma_m_per_s2;
  const double sg = imu.gyro_bias_sigma_rad_per_s;
  Vec24 d;
  d << pos, vel, att, Vec3::Constant(sa * sa), Vec3::Constant(sg * sg), pos, vel, att;
  return d.asDiagonal();
}

Vec18 FilterConfig::noise_psd() const {
  Vec18 q;
  q << Vec3::Constant(imu.accel_noise_psd()), Vec3::Constant(imu.gyro_noise_psd()),
      Vec3::Constant(imu.accel_bias_driving_psd()), Vec3::Constant(imu.gyro_bias_driving_psd()),
      lead.psd_vx(), lead.psd_vy_m2_per_s3, lead.psd_vz_m2_per_s3, lead.psd_roll(),
      lead.psd_pitch(), 0.0;
  return q;
}

IntegrityConfig load_integrity_config(const io::ConfigNode& node) {
  IntegrityConfig c;
  // The gate must not sit below the mean of chi2(6), 6: more than half of the measurements of
  // a consistent filter would be refused and it would starve; 1e6 is a gate that is off.
  c.gate_nis = node.get_in_range("gate_nis", 6.0, 1e6);
  c.reacquire_after = node.get_int("reacquire_after");
  if (c.reacquire_after < 1 || c.reacquire_after > 10000) {
    node.fail("reacquire_after", fmt::format("must be in [1, 10000], got {}", c.reacquire_after));
  }
  // A factor below 1 would narrow the search of a filter that has just lost the target.
  c.reacquire_inflation = node.get_in_range("reacquire_inflation", 1.0, 1e4);
  c.max_inflation = node.get_in_range("max_inflation", 1.0, 1e8);
  if (c.max_inflation < c.reacquire_inflation) {
    node.fail("max_inflation", fmt::format("must be >= reacquire_inflation ({}), got {}",
                                           c.reacquire_inflation, c.max_inflation));
  }
  c.repeated_frame_window_s =
      node.get_in_range_or("repeated_frame_window_s", 0.0, 3600.0, c.repeated_frame_window_s);
  c.agree_frames = node.get_int_in_range_or("agree_frames", 0, 1000, c.agree_frames);
  if (c.agree_frames == 1) {
    // One frame agrees with itself: that would apply any gated frame against a widened prior.
    node.fail("agree_frames", "must be 0 (off) or at least 2, got 1");
  }
  node.finish();
  return c;
}

FilterConfig load_filter_config(const io::ConfigNode& node,
                                const std::vector<std::string>& config_dirs) {
  FilterConfig c;
  c.filter_rate_hz = node.get_in_range("filter_rate_hz", 1e-3, 1000.0);
  c.update_iterations = node.get_int_in_range_or("update_iterations", 1, 50, c.update_iterations);
  c.second_order_lead_velocity =
      node.get_bool_or("second_order_lead_velocity", c.second_order_lead_velocity);
  std::string preset;
  try {
    // A path is the file's own, like every path in a config file: relative to its folder.
    std::string name = node.get_string("imu_preset");
    const std::filesystem::path as_path(name);
    const bool is_path = name.find('/') != std::string::npos || as_path.extension() == ".yaml";
    if (is_path && as_path.is_relative() && !node.file().empty()) {
      const std::filesystem::path resolved =
          (std::filesystem::path(node.file()).parent_path() / as_path).lexically_normal();
      std::error_code ec;
      if (!std::filesystem::is_regular_file(resolved, ec)) {
        node.fail("imu_preset", "no such file '" + resolved.string() + "' (a path in " +
                                    node.file() + " is relative to its folder)");
      }
      name = resolved.string();
    }
    preset = ins::find_imu_preset(name, config_dirs);
  } catch (const io::ConfigError&) {
    throw;
  } catch (const std::runtime_error& e) {
    // Not found: locate the error at the key that names it (the message lists the folders
    // searched and the presets available).
    node.fail("imu_preset", e.what());
  }
  c.imu = ins::load_imu_preset(preset);
  // The covariance steps once per filter period, and a period ends on an IMU sample: a rate
  // above the IMU's would silently run at the IMU's.
  if (c.filter_rate_hz * c.imu.sample_interval_s > 1.0 + 1e-9) {
    node.fail("filter_rate_hz",
              fmt::format("must not exceed the IMU rate ({} Hz of '{}'), got {}",
                          1.0 / c.imu.sample_interval_s, c.imu.name, c.filter_rate_hz));
  }

  const io::ConfigNode cam = node.child("camera");
  const Vec3 lever = cam.get_vec3("lever_arm_W_m");
  // The camera is on the receiver's airframe: metres, not kilometres (a unit slip).
  if (lever.cwiseAbs().maxCoeff() > 100.0) {
    cam.fail("lever_arm_W_m", "every component must be within +/-100 m of the wing's origin");
  }
  const Vec3 rpy_deg = cam.get_vec3("boresight_rpy_deg");
  if (rpy_deg.cwiseAbs().maxCoeff() > 360.0) {
    cam.fail("boresight_rpy_deg", "angles in degrees, each within +/-360");
  }
  c.camera = CameraMount::from_boresight_rpy(lever, rpy_deg * kDegToRad);
  cam.finish();

  const io::ConfigNode lead = node.child("lead_model");
  LeadModelConfig& m = c.lead;
  m.vx_ref_m_per_s = lead.get_in_range("vx_ref_m_per_s", 0.0, 1000.0);
  m.tau_vx_s = lead.get_positive("tau_vx_s");
  m.sigma_vx_m_per_s = lead.get_in_range("sigma_vx_m_per_s", 0.0, 100.0);
  m.psd_vy_m2_per_s3 = lead.get_nonnegative("psd_vy_m2_per_s3");
  m.psd_vz_m2_per_s3 = lead.get_nonnegative("psd_vz_m2_per_s3");
  m.tau_roll_s = lead.get_positive("tau_roll_s");
  m.sigma_roll_rad = lead.get_in_range("sigma_roll_deg", 0.0, 90.0) * kDegToRad;
  m.tau_pitch_s = lead.get_positive("tau_pitch_s");
  m.sigma_pitch_rad = lead.get_in_range("sigma_pitch_deg", 0.0, 90.0) * kDegToRad;
  // Gravity on Earth: 9.78 (equator) to 9.83 (poles) at sea level, 9.72 at 30 km.
  m.g_m_per_s2 = lead.get_in_range("g_m_per_s2", 9.7, 9.9);
  lead.finish();

  const io::ConfigNode init = node.child("initial_uncertainty");
  InitialUncertainty& u = c.initial;
  u.position_m = init.get_positive("position_m");
  if (u.position_m > 1e4)
    init.fail("position_m", fmt::format("must be <= 10000 m, got {}", u.position_m));
  u.velocity_m_per_s = init.get_positive("velocity_m_per_s");
  if (u.velocity_m_per_s > 100.0) {
    init.fail("velocity_m_per_s", fmt::format("must be <= 100 m/s, got {}", u.velocity_m_per_s));
  }
  u.roll_pitch_rad = init.get_in_range("roll_pitch_deg", 1e-9, 90.0) * kDegToRad;
  u.heading_rad = init.get_in_range("heading_deg", 1e-9, 180.0) * kDegToRad;
  init.finish();

  // Absent: the defaults (has() still lets finish() suggest it for "integrty").
  if (node.has("integrity")) c.integrity = load_integrity_config(node.child("integrity"));
  if (node.has("consider")) c.consider = load_consider_config(node.child("consider"));

  node.finish();
  return c;
}

ConsiderConfig load_consider_config(const io::ConfigNode& node) {
  ConsiderConfig c;
  c.boresight_sigma_rad = node.get_in_range_or("boresight_sigma_deg", 0.0, 10.0, 0.0) * kDegToRad;
  c.focal_sigma = node.get_in_range_or("focal_sigma", 0.0, 0.5, 0.0);
  c.principal_point_sigma_px = node.get_in_range_or("principal_point_sigma_px", 0.0, 100.0, 0.0);
  c.distortion_sigma = node.get_in_range_or("distortion_sigma", 0.0, 1.0, 0.0);
  c.model_scale_sigma = node.get_in_range_or("model_scale_sigma", 0.0, 0.5, 0.0);
  const Vec3 p = node.get_vec3_or("pose_bias_sigma_m", Vec3::Zero());
  const Vec3 a = node.get_vec3_or("pose_bias_sigma_deg", Vec3::Zero());
  if ((p.array() < 0.0).any()) node.fail("pose_bias_sigma_m", "sigmas must be >= 0");
  if ((a.array() < 0.0).any()) node.fail("pose_bias_sigma_deg", "sigmas must be >= 0");
  c.pose_bias_sigma << p, a * kDegToRad;
  c.pose_bias_tau_s = node.get_positive_or("pose_bias_tau_s", c.pose_bias_tau_s);
  node.finish();
  return c;
}

MatC ConsiderConfig::covariance() const {
  VecC s = VecC::Zero();
  s.segment<3>(cx::kBoresight).setConstant(boresight_sigma_rad);
  s(cx::kFocal) = focal_sigma;
  s.segment<2>(cx::kPrincipalPoint).setConstant(principal_point_sigma_px);
  s(cx::kDistortion) = distortion_sigma;
  s(cx::kModelScale) = model_scale_sigma;
  s.segment<6>(cx::kPoseBias) = pose_bias_sigma;
  return s.cwiseAbs2().asDiagonal();
}

FilterConfig load_filter_config_file(const std::string& path,
                                     const std::vector<std::string>& config_dirs) {
  const io::ConfigNode root = io::ConfigNode::load_file(path);
  std::vector<std::string> dirs;
  dirs.push_back(std::filesystem::path(path).parent_path().string());
  dirs.insert(dirs.end(), config_dirs.begin(), config_dirs.end());
  FilterConfig c = load_filter_config(root.child("filter"), dirs);
  root.finish();
  return c;
}

}  // namespace prenav::filter
