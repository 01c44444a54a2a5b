#include <prenav/geo/units.hpp>
#include <prenav/io/config.hpp>
#include <prenav/render/model.hpp>
#include <prenav/sim/scenario.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>

using prenav::geo::kDegToRad;

namespace prenav::sim {

namespace fs = std::filesystem;

namespace {

// A 3-vector of non-negative numbers (sigmas), when present.
geo::Vec3 sigma3_or(const io::ConfigNode& node, const std::string& key, const geo::Vec3& fallback,
                    double scale) {
  if (!node.has(key)) return fallback;
  const geo::Vec3 v = node.get_vec3(key);
  if (!v.allFinite() || (v.array() < 0.0).any()) node.fail(key, "every component must be >= 0");
  return v * scale;
}

std::string resolve(const fs::path& base_dir, const std::string& path) {
  const fs::path p(path);
  return (p.is_absolute() ? p : base_dir / p).lexically_normal().string();
}

std::string model_path(const io::ConfigNode& node, const std::string& key,
                       const fs::path& base_dir) {
  const std::string path = resolve(base_dir, node.get_string(key));
  if (!fs::exists(path)) node.fail(key, "no such model file: " + path);
  return path;
}

}  // namespace

const char* sensor_name(SensorKind kind) { return io::name_of(kSensorNames, kind); }

nav::ImageConfig navigator_image_config(const ImageSensorConfig& c) {
  nav::ImageConfig i;
  i.model_path = c.model_path;
  i.renderer = c.renderer;
  i.update = c.update;
  if (c.jitter.add_to_R) i.extra_R_sigma = c.jitter.sigma;
  return i;
}

nav::NavigatorConfig navigator_config(const Scenario& s) {
  nav::NavigatorConfig c;
  c.filter = s.filter;
  c.mode = nav::WorkerMode::kSynchronous;
  c.has_image = s.sensor == SensorKind::kImage;
  if (c.has_image) c.image = navigator_image_config(s.image);
  // A frame every epoch of the sensor rate, a log mark every log epoch.
  c.max_frame_rate_hz = std::max({c.max_frame_rate_hz, s.sensor_rate_hz, s.log_rate_hz});
  return c;
}

replay::ReplayConfig replay_config_of(const Scenario& s) {
  replay::ReplayConfig c;
  c.name = s.name;
  c.navigator = navigator_config(s);
  return c;
}

io::ImuSensorInfo imu_sensor_info(const Scenario& s) {
  const ins::ImuErrorModel& m = s.filter.imu;
  io::ImuSensorInfo i;
  i.rate_hz = 1.0 / m.sample_interval_s;
  i.preset = m.name;
  // Kalibr's white-noise densities are the random walks; its random walks the bias drives.
  i.gyroscope_noise_density = m.gyro_arw_rad_per_sqrt_s;
  i.gyroscope_random_walk = std::sqrt(m.gyro_bias_driving_psd());
  i.accelerometer_noise_density = m.accel_vrw_m_per_s_per_sqrt_s;
  i.accelerometer_random_walk = std::sqrt(m.accel_bias_driving_psd());
  return i;
}

std::optional<io::CameraSensorInfo> camera_sensor_info(const Scenario& s) {
  if (s.sensor != SensorKind::kImage) return std::nullopt;
  return io::CameraSensorInfo{s.sensor_rate_hz, s.image.renderer.camera, s.filter.camera};
}

long epoch_step(long k, double rate_hz, double imu_dt_s) {
  return std::lround(static_cast<double>(k) / (rate_hz * imu_dt_s));
}

Scenario read_scenario(const std::string& path, const std::vector<std::string>& config_dirs) {
  const io::ConfigNode root = io::ConfigNode::load_file(path);
  const fs::path dir = fs::absolute(fs::path(path)).parent_path();
  Scenario s;
  s.source_file = path;

  const io::ConfigNode head = root.child("scenario");
  s.name = head.get_string("name");
  if (s.name.empty() || s.name.find_first_of("/\\ ") != std::string::npos) {
    head.fail("name", "must be a non-empty word (it names output files)");
  }
  s.description = head.get_string_or("description", "");
  s.duration_s = head.has("duration_s") ? head.get_in_range("duration_s", 0.1, 36000.0) : 60.0;
  s.runs = head.get_int_or("runs", 30);
  if (s.runs < 1) head.fail("runs", "must be >= 1");
  const int seed = head.get_int_or("seed", 1);
  if (seed < 0) head.fail("seed", "must be >= 0");
  s.seed = static_cast<std::uint64_t>(seed);
  const bool has_log_rate = head.has("log_rate_hz");
  if (has_log_rate) s.log_rate_hz = head.get_in_range("log_rate_hz", 1e-3, 1000.0);
  head.finish();

  const io::ConfigNode traj = root.child("trajectory");
  s.trajectory = dynamics::read_level_flight_config(traj);
  if (s.trajectory.duration_s < s.duration_s) {
    traj.fail("duration_s", "the trajectory (" + std::to_string(s.trajectory.duration_s) +
                                " s) must cover the scenario duration (" +
                                std::to_string(s.duration_s) + " s)");
  }
  s.formation = dynamics::read_formation_config(root.child("formation"));

  std::vector<std::string> dirs{dir.string(), dir.parent_path().string()};
  dirs.insert(dirs.end(), config_dirs.begin(), config_dirs.end());
  s.filter = filter::load_filter_config(root.child("filter"), dirs);

  if (root.has("initial_error")) {
    const io::ConfigNode ie = root.child("initial_error");
    s.initial_error.lead_position_ned_sigma_m =
        sigma3_or(ie, "lead_position_ned_sigma_m", geo::Vec3::Zero(), 1.0);
    s.initial_error.lead_rpy_sigma_rad =
        sigma3_or(ie, "lead_rpy_sigma_deg", geo::Vec3::Zero(), kDegToRad);
    s.initial_error.enlarge_covariance = ie.get_bool_or("enlarge_covariance", true);
    s.initial_error.from_covariance = ie.get_bool_or("from_covariance", false);
    ie.finish();
  }

  if (root.has("faults")) {
    s.faults = read_fault_config(root.child("faults"), s.duration_s);
  } else {
    (void)root.get_string_or("faults", "");  // a known key for finish()'s suggestions
  }

  const io::ConfigNode sensor = root.child("sensor");
  s.sensor = sensor.get_enum("type", kSensorNames);
  s.sensor_rate_hz = sensor.get_in_range_or("rate_hz", 1e-3, 100.0, s.sensor_rate_hz);
  if (s.sensor != SensorKind::kNone && s.sensor_rate_hz * s.filter.imu.sample_interval_s > 0.5) {
    sensor.fail("rate_hz", "must be below half the IMU rate");
  }
  if (!has_log_rate) s.log_rate_hz = s.sensor == SensorKind::kNone ? 1.0 : s.sensor_rate_hz;

  if (sensor.has("synthetic")) {
    const io::ConfigNode syn = sensor.child("synthetic");
    s.synthetic.sigma.head<3>() =
        sigma3_or(syn, "sigma_position_m", s.synthetic.sigma.head<3>(), 1.0);
    s.synthetic.sigma.tail<3>() =
        sigma3_or(syn, "sigma_attitude_deg", s.synthetic.sigma.tail<3>() / kDegToRad, kDegToRad);
    if ((s.synthetic.sigma.array() <= 0.0).any()) {
      syn.fail("sigma_position_m", "every sigma must be > 0 (R must be positive definite)");
    }
    syn.finish();
  } else if (s.sensor == SensorKind::kSynthetic) {
    sensor.fail("synthetic", "type synthetic needs a 'synthetic' mapping");
  }

  if (sensor.has("image")) {
    const io::ConfigNode img = sensor.child("image");
    ImageSensorConfig& c = s.image;
    c.model_path = model_path(img, "model", dir);
    c.truth_model_path =
        img.has("truth_model") ? model_path(img, "truth_model", dir) : c.model_path;
    c.renderer = render::RendererConfig::from_config(img.child("renderer"));
    c.update = img.has("update") ? update::UpdateConfig::from_config(img.child("update"))
                                 : update::UpdateConfig{};
    if (img.has("jitter")) {
      const io::ConfigNode j = img.child("jitter");
      c.jitter.sigma.head<3>() = sigma3_or(j, "sigma_position_m", geo::Vec3::Zero(), 1.0);
      c.jitter.sigma.tail<3>() = sigma3_or(j, "sigma_attitude_deg", geo::Vec3::Zero(), kDegToRad);
      c.jitter.add_to_R = j.get_bool_or("add_to_R", true);
      j.finish();
    }
    c.noise_sigma = img.get_in_range_or("noise_sigma", 0.0, 128.0, c.noise_sigma);
    c.blur_sigma_px = img.get_in_range_or("blur_sigma_px", 0.0, 50.0, c.blur_sigma_px);
    // The formation's boom is the tanker's: its model's sidecar data where the scenario gives
    // none. A model without them (another aircraft, a partial sidecar) is refused: the
    // KC-135 defaults of dynamics::FormationGeometry would place the receiver by another
    // tanker's boom, silently.
    if (!s.formation.boom_given) {
      const render::ModelFormation f = render::read_model_formation(c.model_path);
      if (const std::string missing = f.missing(); !missing.empty()) {
        img.fail("model",
                 "the formation's boom comes from the tanker model (formation.geometry "
                 "gives none), but its sidecar " +
                     c.model_path + " lacks " + missing +
                     ": give the boom there or in formation.geometry (boom_pivot_L_m, "
                     "boom_length_m, boom_elevation_deg)");
      }
      take_model_boom(s.formation.geometry, f);
    }
    if (img.has("truth")) {
      c.truth = read_truth_config(img.child("truth"), dir.string());
      if (c.truth.model_path.empty()) c.truth.model_path = c.truth_model_path;
      c.truth_model_path = c.truth.model_path;
    }
    img.finish();
  } else if (s.sensor == SensorKind::kImage) {
    sensor.fail("image", "type image needs an 'image' mapping");
  }
  sensor.finish();
  root.finish();
  return s;
}

void take_model_boom(dynamics::FormationGeometry& g, const render::ModelFormation& f) {
  if (f.boom_pivot_L_m) g.boom_pivot_L_m = *f.boom_pivot_L_m;
  if (f.boom_length_m) g.boom_length_m = *f.boom_length_m;
  if (f.boom_elevation_deg) g.boom_elevation_rad = *f.boom_elevation_deg * kDegToRad;
}

}  // namespace prenav::sim
