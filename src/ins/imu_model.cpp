#include <prenav/geo/units.hpp>
#include <prenav/ins/imu_model.hpp>

#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <set>
#include <stdexcept>

using prenav::geo::kDegToRad;

namespace prenav::ins {

namespace {
constexpr double kHourToSecond = 3600.0;
constexpr double kSqrtHourToSqrtSecond = 60.0;  // sqrt(3600 s)

}  // namespace

ImuErrorModel ImuErrorModel::ideal(double sample_interval_s) {
  ImuErrorModel m;
  m.name = "ideal";
  m.sample_interval_s = sample_interval_s;
  return m;
}

// The one place where datasheet units become SI.
ImuErrorModel imu_model_from_config(const io::ConfigNode& node) {
  ImuErrorModel m;
  m.name = node.get_string("name");
  m.sample_interval_s = node.get_positive("sample_interval_ms") * 1e-3;
  m.gyro_bias_sigma_rad_per_s =
      node.get_nonnegative("gyro_bias_sigma_deg_per_hr") * kDegToRad / kHourToSecond;
  m.gyro_bias_time_constant_s = node.get_positive("gyro_bias_time_constant_hr") * kHourToSecond;
  m.gyro_arw_rad_per_sqrt_s =
      node.get_nonnegative("arw_deg_per_sqrt_hr") * kDegToRad / kSqrtHourToSqrtSecond;
  m.gyro_scale_factor_sigma = node.get_nonnegative("gyro_scale_factor_sigma_ppm") * 1e-6;
  m.accel_bias_sigma_m_per_s2 = node.get_nonnegative("accel_bias_sigma_m_per_s2");
  m.accel_bias_time_constant_s = node.get_positive("accel_bias_time_constant_hr") * kHourToSecond;
  m.accel_vrw_m_per_s_per_sqrt_s =
      node.get_nonnegative("vrw_m_per_s_per_sqrt_hr") / kSqrtHourToSqrtSecond;
  m.accel_scale_factor_sigma = node.get_nonnegative("accel_scale_factor_sigma_ppm") * 1e-6;
  node.finish();
  return m;
}

ImuErrorModel load_imu_preset(const std::string& path) {
  return imu_model_from_config(io::ConfigNode::load_file(path));
}

std::string find_imu_preset(const std::string& name_or_path,
                            const std::vector<std::string>& config_dirs) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const bool looks_like_path =
      name_or_path.find('/') != std::string::npos || fs::path(name_or_path).extension() == ".yaml";
  if (looks_like_path || fs::is_regular_file(name_or_path, ec)) return name_or_path;

  std::vector<fs::path> dirs;
  if (const char* env = std::getenv("PRENAV_CONFIG_DIR"); env != nullptr && *env != '\0') {
    dirs.emplace_back(fs::path(env) / "imu");
  }
  for (const auto& d : config_dirs) dirs.emplace_back(fs::path(d) / "imu");

  std::string searched;
  std::set<std::string> available;
  for (const auto& dir : dirs) {
    const fs::path candidate = dir / (name_or_path + ".yaml");
    if (fs::is_regular_file(candidate, ec)) return candidate.string();
    searched += fmt::format("\n  {}", candidate.string());
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
      if (it->path().extension() == ".yaml") available.insert(it->path().stem().string());
    }
  }
  std::string known;
  for (const auto& a : available) known += (known.empty() ? "" : ", ") + a;
  throw std::runtime_error(fmt::format("IMU preset '{}' not found; searched:{}\navailable: {}",
                                       name_or_path, searched, known.empty() ? "(none)" : known));
}

}  // namespace prenav::ins
