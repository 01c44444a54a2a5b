#pragma once
// Truth frames the prediction did not draw (issue 12): the camera images of a simulated run,
// made independently of the image update's model of them. Every effect is drawn per run from
// the run's own stream, so ensembles stay reproducible and shardable.
//
//   truth:                       # optional mapping of a scenario's sensor.image; every key
//   optional
//     model: ../../assets/kc135r.yaml   # the truth airframe (default: the prediction's model)
//     exclude_parts: [chute]     # parts (name or material substrings) the truth leaves out
//     airframe:                  # how the real tanker differs from the model
//       scale_sigma: 0.003       #   model-scale error (fraction), about the model's origin
//       wing_tip_deflection_m: 0.0          # upward tip deflection (mean) beyond the model's
//                                           #   own (its sidecar's 1-g bend)
//       wing_tip_deflection_sigma_m: 0.3    #   its per-run spread
//       wing_flex_sigma_m: 0.1   #   its time-varying part (turbulence), Gauss-Markov
//       wing_flex_tau_s: 2
//       control_surface_sigma_deg: 1.5      # ruddevators, ailerons, rudder (Gauss-Markov)
//       control_surface_tau_s: 3
//       boom_elevation_sigma_deg: 2         # the boom's motion about its pivot
//       boom_azimuth_sigma_deg: 2
//       boom_extension_sigma_m: 0.5
//       boom_tau_s: 5
//       shape_sigma_m: 0.05      #   smooth shape differences (RMS displacement)
//       shape_wavelength_m: 12
//     ir:                        # the IR signature
//       temperature_sigma: 0.04  #   per material, around the sidecar's (0..1 scale)
//       engine_sigma: 0.06       #   the engines hotter or cooler together
//       sun_gradient: 0.05       #   upper surfaces warmer by up to this
//       gamma: 1.0               #   radiometric non-linearity I -> 255 (I / 255)^gamma
//       gamma_sigma: 0.05
//     sensor:                    # the detector (8-bit levels)
//       supersample: 3           #   pixel-area integration of a finer render
//       blur_sigma_px: 0.7       #   optics (MTF), Gaussian
//       noise_sigma: 3           #   NETD-like white noise
//       fixed_gain_sigma: 0.01   #   fixed pattern, per pixel
//       fixed_offset_sigma: 1.5
//       gain_drift_sigma: 0.02   #   slow global drift (Gauss-Markov)
//       offset_drift_sigma: 2
//       drift_tau_s: 30
//       agc: true                #   automatic gain control into 8 bits (percentiles to 16..240)
//       agc_tau_s: 2
//       dead_pixels: 6
//     optics:                    # the true camera; the filter keeps the calibrated belief
//       focal_sigma: 0.002       #   fx, fy scaled together (fraction)
//       principal_point_sigma_px: 0.5
//       boresight_sigma_deg: 0.05
//       lever_arm_sigma_m: 0.002
//       time_offset_sigma_s: 0.001
//       distortion_sigma: 0.05   #   the true distortion differs by this fraction of it
//     background:                # the sky and what lies below the horizon (8-bit radiance)
//       sky_zenith: 20
//       sky_horizon: 70
//       ground: 95
//       cloud_cover: 0.3         #   fraction of the sky
//       cloud_contrast: 35       #   warmer than the sky by up to this
//       cloud_scale_deg: 6
//       cloud_drift_deg_per_s: 0.3
//       cloud_evolve_s: 30
//     motion:                    # relative motion (dynamics/perturbed_flight.hpp)
//       lead: true               #   the tanker moves with the filter's lead model statistics
//       lead_roll_sigma_deg: 0.5 #   ... but for its roll, when given (with lead_roll_tau_s):
//       lead_roll_tau_s: 10      #   a turn's model widens roll to hold the bank
//       receiver_position_sigma_m: [0.5, 0.3, 0.3]
//       receiver_position_tau_s: 8
//       receiver_attitude_sigma_deg: [0.5, 0.5, 0.5]
//       receiver_attitude_tau_s: 4
//       turbulence_position_sigma_m: 0.05
//       turbulence_attitude_sigma_deg: 0.1
//       turbulence_tau_s: 0.3
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/perturbed_flight.hpp>
#include <prenav/dynamics/spectral_process.hpp>
#include <prenav/geo/relative_pose.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/render/model.hpp>

#include <opencv2/core.hpp>

#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace prenav::io {
class ConfigNode;
}

namespace prenav::sim {

struct TruthAirframeConfig {
  double scale_sigma = 0.0;
  double wing_tip_deflection_m = 0.0;
  double wing_tip_deflection_sigma_m = 0.0;
  double wing_flex_sigma_m = 0.0;
  double wing_flex_tau_s = 2.0;
  double control_surface_sigma_rad = 0.0;
  double control_surface_tau_s = 3.0;
  double boom_elevation_sigma_rad = 0.0;
  double boom_azimuth_sigma_rad = 0.0;
  double boom_extension_sigma_m = 0.0;
  double boom_tau_s = 5.0;
  double shape_sigma_m = 0.0;
  double shape_wavelength_m = 12.0;
  bool any() const;
};

struct TruthIrConfig {
  double temperature_sigma = 0.0;
  double engine_sigma = 0.0;
  double sun_gradient = 0.0;
  double gamma = 1.0;
  double gamma_sigma = 0.0;
};

struct TruthSensorConfig {
  int supersample = 1;
  double blur_sigma_px = 0.0;
  double noise_sigma = 0.0;
  double fixed_gain_sigma = 0.0;
  double fixed_offset_sigma = 0.0;
  double gain_drift_sigma = 0.0;
  double offset_drift_sigma = 0.0;
  double drift_tau_s = 30.0;
  bool agc = false;
  double agc_tau_s = 2.0;
  int dead_pixels = 0;
};

struct TruthOpticsConfig {
  double focal_sigma = 0.0;
  double principal_point_sigma_px = 0.0;
  double boresight_sigma_rad = 0.0;
  double lever_arm_sigma_m = 0.0;
  double time_offset_sigma_s = 0.0;
  double distortion_sigma = 0.0;
  bool any() const;
};

struct TruthBackgroundConfig {
  bool enabled = false;
  double sky_zenith = 20.0;
  double sky_horizon = 70.0;
  double ground = 95.0;
  double cloud_cover = 0.0;
  double cloud_contrast = 35.0;
  double cloud_scale_rad = 6.0 * 3.14159265358979323846 / 180.0;
  double cloud_drift_rad_per_s = 0.3 * 3.14159265358979323846 / 180.0;
  double cloud_evolve_s = 30.0;
};

struct TruthMotionConfig {
  bool lead = false;
  // The tanker's roll statistics when they differ from the filter's lead model (a turn, where
  // the model's roll spread is widened to hold the bank); NaN: the filter's.
  double lead_roll_sigma_rad = std::numeric_limits<double>::quiet_NaN();
  double lead_roll_tau_s = std::numeric_limits<double>::quiet_NaN();
  dynamics::WanderConfig receiver;
  bool any() const { return lead || receiver.any(); }
};

struct TruthConfig {
  bool enabled = false;    // a truth mapping was given
  std::string model_path;  // the truth airframe (absolute after reading; empty: the prediction's)
  std::vector<std::string> exclude_parts;
  TruthAirframeConfig airframe;
  TruthIrConfig ir;
  TruthSensorConfig sensor;
  TruthOpticsConfig optics;
  TruthBackgroundConfig background;
  TruthMotionConfig motion;
  /// Whether the frames differ from the prediction's own renders (anything but motion set):
  /// else the simulator renders them with the prediction's renderer, as without a truth block.
  bool draws_frames() const;
};

/// Read a `truth` mapping (see above); model paths relative to `base_dir`. ConfigError with
/// file:line:key for every invalid value.
TruthConfig read_truth_config(const io::ConfigNode& node, const std::string& base_dir);

/// The true camera of one run, against the filter's belief: C_W_c_true = C_dW_c C_W_c (a small
/// rotation of the camera axes), p_c_true = p_c + dp_c_W, frames taken at t + dt but stamped
/// t, and the true intrinsics and lens.
struct TrueCamera {
  geo::Mat3 rotation = geo::Mat3::Identity();  // C_dW_c, in camera axes
  geo::Vec3 lever_arm_error_W_m = geo::Vec3::Zero();
  double time_offset_s = 0.0;
  render::CameraIntrinsics intrinsics;
};

/// A thread's truth-frame maker: the truth airframe's renderer and the sensor model. One run
/// at a time: start_run() draws the run's effects, frame() makes its frames in time order.
class TruthFrames {
 public:
  /// `camera`: the believed sensor camera (its lens included); `truth_mesh`: the truth
  /// airframe as loaded; `geometry`: where the boom's pivot is.
  TruthFrames(const TruthConfig& config, const render::RendererConfig& renderer,
              const render::Mesh& truth_mesh, const dynamics::FormationGeometry& geometry);
  ~TruthFrames();
  TruthFrames(const TruthFrames&) = delete;
  TruthFrames& operator=(const TruthFrames&) = delete;

  /// The run's draws, from `rng`; returns its true camera.
  TrueCamera start_run(std::mt19937_64& rng, double t0_s);
  /// The frame at t_s of the tanker at `pose` in the true camera, whose attitude in the local
  /// NED frame is C_c_n (for the sky): 8-bit, the believed camera's size.
  cv::Mat frame(double t_s, const geo::RelativePose& pose, const geo::Mat3& C_c_n);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace prenav::sim
