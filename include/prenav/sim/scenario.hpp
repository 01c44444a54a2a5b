#pragma once
// A Monte Carlo scenario of the thesis's section 4.2: the truth (lead trajectory and the
// wing's formation), the filter, the initial errors, the relative-pose sensor (rendered images
// searched by the image update, or a synthetic pose sensor) and the ensemble size, read from
// one validated YAML file (every error names file:line:key; unknown keys are refused).
//
//   scenario:
//     name: precontact_nav
//     description: "..."
//     duration_s: 60            # default 60
//     runs: 30                  # default 30
//     seed: 1                   # default 1
//     log_rate_hz: 1            # default: the sensor rate (1 Hz when updates are off)
//   trajectory: {...}           # dynamics::read_level_flight_config
//   formation: {...}            # dynamics::read_formation_config
//   filter: {...}               # filter::load_filter_config (IMU preset, lead model, camera
//                               # mount, Table 4.2); its IMU preset also drives the simulator
//   initial_error:              # optional; default: the filter starts at the truth (thesis)
//     lead_position_ned_sigma_m: [0, 5, 0]   # random lead position error, N(0, sigma^2)
//     lead_rpy_sigma_deg: [2, 0, 0]          # random lead roll/pitch/yaw error
//     enlarge_covariance: true               # P0 of those states >= sigma^2 (default true)
//     from_covariance: false                 # true: every state's error drawn from P0
//   sensor:
//     type: image               # image | synthetic | none (free inertial)
//     rate_hz: 1                # default 1 Hz, as in the thesis
//     synthetic:                # type synthetic: truth pose [+] N(0, R)
//       sigma_position_m: [0.05, 0.05, 0.1]
//       sigma_attitude_deg: [0.1, 0.1, 0.1]
//     image:                    # type image
//       model: ../../assets/kc135r.yaml   # prediction model (paths relative to this file)
//       truth_model: ...        # optional: the "real" tanker (default: the same model)
//       renderer: {...}         # render::RendererConfig::from_config (camera intrinsics ...)
//       update: {...}           # update::UpdateConfig::from_config (search, metric, limits)
//       jitter:                 # truth-image pose jitter (section 4.2), optional
//         sigma_position_m: [0.01, 0.01, 0.01]
//         sigma_attitude_deg: [0.02, 0.02, 0.02]
//         add_to_R: true        # the filter knows the jitter's size (default true)
//       noise_sigma: 0          # optional additive Gaussian pixel noise (8-bit levels)
//       blur_sigma_px: 0        # optional Gaussian blur of the truth image
//       truth: {...}            # optional: frames independent of the prediction
//                               # (sim/truth_frames.hpp)
//   faults: {...}               # optional fault injection, sim/faults.hpp
#include <prenav/dynamics/config.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/filter/config.hpp>
#include <prenav/geo/relative_pose.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/nav/navigator.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/replay/replay.hpp>
#include <prenav/sim/faults.hpp>
#include <prenav/sim/truth_frames.hpp>
#include <prenav/update/image_update.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace prenav::sim {

enum class SensorKind { kNone, kSynthetic, kImage };
inline constexpr io::EnumName<SensorKind> kSensorNames[] = {{SensorKind::kNone, "none"},
                                                            {SensorKind::kSynthetic, "synthetic"},
                                                            {SensorKind::kImage, "image"}};
const char* sensor_name(SensorKind kind);

struct InitialErrorConfig {
  geo::Vec3 lead_position_ned_sigma_m = geo::Vec3::Zero();
  geo::Vec3 lead_rpy_sigma_rad = geo::Vec3::Zero();
  bool enlarge_covariance = true;
  // The whole initial error drawn from the filter's P0 (Table 4.2 and the bias sigmas), as a
  // filter started from a real alignment would be (the other keys then add nothing).
  bool from_covariance = false;
  bool any() const {
    return from_covariance || (lead_position_ned_sigma_m.array() > 0.0).any() ||
           (lead_rpy_sigma_rad.array() > 0.0).any();
  }
};

struct JitterConfig {
  geo::Vec6 sigma = geo::Vec6::Zero();  // [m m m rad rad rad], RelativePose perturbation
  bool add_to_R = true;
};

struct ImageSensorConfig {
  std::string model_path;        // prediction model sidecar (absolute after reading)
  std::string truth_model_path;  // the "real" tanker; equals model_path unless configured
  render::RendererConfig renderer;
  update::UpdateConfig update;
  JitterConfig jitter;
  double noise_sigma = 0.0;  // 8-bit levels
  double blur_sigma_px = 0.0;
  // Truth frames independent of the prediction (sim/truth_frames.hpp): the truth airframe,
  // IR signature, sensor, true camera, background and relative motion, drawn per run.
  TruthConfig truth;
};

struct SyntheticSensorConfig {
  geo::Vec6 sigma = (geo::Vec6() << 0.05, 0.05, 0.1, 1.7e-3, 1.7e-3, 1.7e-3).finished();
};

struct Scenario {
  std::string name;
  std::string description;
  std::string source_file;  // the YAML it came from ("" when built in code)
  double duration_s = 60.0;
  int runs = 30;
  std::uint64_t seed = 1;
  double log_rate_hz = 1.0;

  dynamics::LevelFlightConfig trajectory;
  dynamics::FormationConfig formation;
  filter::FilterConfig filter;
  InitialErrorConfig initial_error;
  FaultConfig faults;  // optional `faults` mapping (sim/faults.hpp); default: none

  SensorKind sensor = SensorKind::kImage;
  double sensor_rate_hz = 1.0;
  SyntheticSensorConfig synthetic;
  ImageSensorConfig image;
};

/// The navigator a scenario's runs drive (kSynchronous: the simulator measures each frame
/// before it moves on), and its image part: the prediction model, renderer and update, with
/// the truth jitter added to R when add_to_R.
nav::NavigatorConfig navigator_config(const Scenario& s);
nav::ImageConfig navigator_image_config(const ImageSensorConfig& c);

/// The replay of a dataset this scenario recorded (prenav_sim --write-dataset): its filter and
/// image update, named after it.
replay::ReplayConfig replay_config_of(const Scenario& s);

/// The imu0/sensor.yaml of a scenario's IMU (rate, Kalibr noise, preset name) and the
/// cam0/sensor.yaml of its image sensor (none unless the sensor is `image`), for
/// io::DatasetWriter.
io::ImuSensorInfo imu_sensor_info(const Scenario& s);
std::optional<io::CameraSensorInfo> camera_sensor_info(const Scenario& s);

/// Read and validate a scenario file. Model paths are resolved relative to the file; the IMU
/// preset is looked up in the file's folder, its parent, then `config_dirs`.
Scenario read_scenario(const std::string& path, const std::vector<std::string>& config_dirs);

/// The boom keys a tanker model's sidecar gives (render::read_model_formation), put into `g`
/// (the keys it lacks leave g's as they are).
void take_model_boom(dynamics::FormationGeometry& g, const render::ModelFormation& f);

/// The IMU step index of the k-th epoch of a rate (epochs at t0 + k / rate_hz, snapped to the
/// IMU grid t0 + i dt).
long epoch_step(long k, double rate_hz, double imu_dt_s);

}  // namespace prenav::sim
