#pragma once
// IMU error model of the thesis, (3.1)-(3.4), with the parameters of Table 4.1.
//
//   f_m     = (1 + s_a) f     + a + w_a      (3.1)   a: accelerometer bias
//   omega_m = (1 + s_g) omega + b + w_b      (3.2)   b: gyro bias
//   a' = -a / tau_a + w_abias                (3.3)   first-order Gauss-Markov
//   b' = -b / tau_b + w_bias                 (3.4)
// with per-axis scale-factor errors s drawn once per run (Table 4.1 lists them), white noise
// w given by the angular / velocity random walk, and stationary biases of standard deviation
// sigma. All members are SI; the datasheet units of a preset file are converted in exactly one
// place, imu_model_from_config().
//
// A grade is a YAML preset (config/imu/<name>.yaml), e.g. for the HG-1700:
//   name: HG-1700
//   sample_interval_ms: 10.0
//   gyro_bias_sigma_deg_per_hr: 1.0
//   gyro_bias_time_constant_hr: 1.0
//   arw_deg_per_sqrt_hr: 0.3
//   gyro_scale_factor_sigma_ppm: 150
//   accel_bias_sigma_m_per_s2: 0.0098
//   accel_bias_time_constant_hr: 1.0
//   vrw_m_per_s_per_sqrt_hr: 0.57
//   accel_scale_factor_sigma_ppm: 300
// Every key is required; sigmas and random walks must be >= 0, the interval and the time
// constants > 0; unknown keys are refused. A new grade needs only a new file.
#include <prenav/io/config.hpp>

#include <string>
#include <vector>

namespace prenav::ins {

struct ImuErrorModel {
  std::string name;
  double sample_interval_s = 0.01;
  double gyro_bias_sigma_rad_per_s = 0.0;      // stationary std of b
  double gyro_bias_time_constant_s = 3600.0;   // tau_b
  double gyro_arw_rad_per_sqrt_s = 0.0;        // angular random walk
  double gyro_scale_factor_sigma = 0.0;        // dimensionless (ppm * 1e-6)
  double accel_bias_sigma_m_per_s2 = 0.0;      // stationary std of a
  double accel_bias_time_constant_s = 3600.0;  // tau_a
  double accel_vrw_m_per_s_per_sqrt_s = 0.0;   // velocity random walk
  double accel_scale_factor_sigma = 0.0;       // dimensionless

  // Continuous-time densities for the filter's process noise Q (two-sided PSDs).
  /// Gyro white noise w_b: ARW^2, rad^2/s.
  double gyro_noise_psd() const { return gyro_arw_rad_per_sqrt_s * gyro_arw_rad_per_sqrt_s; }
  /// Accelerometer white noise w_a: VRW^2, (m/s^2)^2/Hz = m^2/s^3.
  double accel_noise_psd() const {
    return accel_vrw_m_per_s_per_sqrt_s * accel_vrw_m_per_s_per_sqrt_s;
  }
  /// Driving noise of (3.4), 2 sigma^2 / tau (keeps the stationary variance at sigma^2),
  /// (rad/s)^2/s.
  double gyro_bias_driving_psd() const {
    return 2.0 * gyro_bias_sigma_rad_per_s * gyro_bias_sigma_rad_per_s / gyro_bias_time_constant_s;
  }
  /// Driving noise of (3.3), 2 sigma^2 / tau, (m/s^2)^2/s.
  double accel_bias_driving_psd() const {
    return 2.0 * accel_bias_sigma_m_per_s2 * accel_bias_sigma_m_per_s2 / accel_bias_time_constant_s;
  }

  /// The error-free IMU (every sigma zero), e.g. to generate ideal samples.
  static ImuErrorModel ideal(double sample_interval_s);
};

/// Read a preset mapping (keys above, datasheet units) and convert it to SI. Any problem is
/// an io::ConfigError naming the file, line and key; unknown keys are refused.
ImuErrorModel imu_model_from_config(const io::ConfigNode& node);

/// Load a preset file.
ImuErrorModel load_imu_preset(const std::string& path);

/// Resolve a preset name ("hg1700") or a path to a preset file. A string naming an existing
/// file (or containing '/' or ending in ".yaml") is taken as a path. Otherwise <dir>/imu/
/// <name>.yaml is tried for $PRENAV_CONFIG_DIR (when set) and then each of `config_dirs` in
/// order (the apps pass <source>/config and the installed share/prenav/config). Not found ->
/// std::runtime_error listing the places searched and the presets found there.
std::string find_imu_preset(const std::string& name_or_path,
                            const std::vector<std::string>& config_dirs);

}  // namespace prenav::ins
