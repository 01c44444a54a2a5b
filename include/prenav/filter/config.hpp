#pragma once
// Configuration of the relative-navigation EKF: lead model (3.9)-(3.14), wing IMU error model
// (3.1)-(3.4), initial uncertainties (Table 4.2), camera mount (2.42)-(2.43) and rates.
// SI inside; the YAML file (config/filter.yaml) carries degrees and the units in the key names.
#include <prenav/filter/state.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/ins/imu_model.hpp>

#include <string>
#include <vector>

namespace prenav::io {
class ConfigNode;
}

namespace prenav::filter {

/// The lead's stochastic kinematic model, section 3.1.2.
///
/// Choice for (3.9): v_x is modelled as a known reference speed plus a first-order
/// Gauss-Markov deviation, v_x = vx_ref + d with d' = -d / tau_vx + w. A Gauss-Markov process
/// on v_x itself would pull a tanker's 200 m/s toward zero at 200/tau m/s^2 (metres of false
/// along-track drift per minute for any usable tau); about a reference it only pulls toward
/// the briefed refuelling speed. vx_ref is the briefed ground speed, or the lead's initial
/// estimated v_x when not given (vx_ref_m_per_s <= 0). The Jacobian -1/tau of (3.15) is the
/// same either way.
struct LeadModelConfig {
  double vx_ref_m_per_s = 0.0;       // <= 0: use the initial estimate
  double tau_vx_s = 60.0;            // correlation time of the v_x deviation
  double sigma_vx_m_per_s = 0.5;     // steady-state sigma of the v_x deviation
  double psd_vy_m2_per_s3 = 2.5e-3;  // white-noise PSD driving v_y (3.10)
  double psd_vz_m2_per_s3 = 2.5e-3;  // white-noise PSD driving v_z (3.11)
  double tau_roll_s = 10.0;          // (3.12)
  double sigma_roll_rad = 0.5 * geo::kDegToRad;
  double tau_pitch_s = 10.0;  // (3.13)
  double sigma_pitch_rad = 0.3 * geo::kDegToRad;
  double g_m_per_s2 = 9.80665;  // g of the turn kinematics (3.14)

  // Driving PSDs of the Gauss-Markov processes, 2 sigma^2 / tau.
  double psd_vx() const { return 2.0 * sigma_vx_m_per_s * sigma_vx_m_per_s / tau_vx_s; }
  double psd_roll() const { return 2.0 * sigma_roll_rad * sigma_roll_rad / tau_roll_s; }
  double psd_pitch() const { return 2.0 * sigma_pitch_rad * sigma_pitch_rad / tau_pitch_s; }
};

/// Table 4.2: 1-sigma initial uncertainties, the same for both aircraft (NED for positions
/// and velocities; roll/pitch/heading). The lead's v_L is in its body frame; the wing's psi is
/// a rotation vector in NED, its level components taken as the roll/pitch sigma and its down
/// component as the heading sigma (exact for a level aircraft). Biases start at the IMU
/// model's sigmas.
struct InitialUncertainty {
  double position_m = 5.0;
  double velocity_m_per_s = 0.1;
  double roll_pitch_rad = 1.0 * geo::kDegToRad;
  double heading_rad = 5.0 * geo::kDegToRad;
};

/// Measurement integrity (filter/health.hpp): the NIS gate on relative-pose measurements and
/// the re-acquisition policy after consecutive rejections.
struct IntegrityConfig {
  // Reject a measurement whose NIS exceeds this. NIS ~ chi2(6) for a consistent filter;
  // 22.46 is its 99.9 % point, so one good measurement in a thousand is rejected.
  double gate_nis = 22.46;
  // K: after this many consecutive rejected updates (gated, no target, search failed) the
  // filter is presumed lost and re-acquires.
  int reacquire_after = 5;
  // While re-acquiring: the image update's prior H P H^T is multiplied by this (variance
  // factor; the perturbations widen by its square root), and a measurement the gate rejected
  // is tried again against lambda H P H^T + R and, if it passes, applied with P inflated by
  // lambda. Each further K rejections multiply the factor again, up to max_inflation.
  double reacquire_inflation = 4.0;
  double max_inflation = 100.0;
  // Evidence against the prior (issue 20, section 4): when this many consecutive measured
  // frames were all gated, the navigator tries the hypothesis that the prior, not the
  // measurements, is wrong. From the first of them, P is widened by the initial covariance P0
  // (the acquisition's uncertainty) and that frame applied if it passes the gate against the
  // widened prior; every later one must then pass the ordinary gate against the estimate the
  // earlier ones made. If all do, the frames agree with each other under the filter's own
  // motion and noise model while each disagreed with the prior, and that history replaces the
  // gated one (a re-initialisation, HealthCounts::reinitialised); if any fails, nothing
  // changes and the run is not tried again from the same frame. 0: off; else >= 2 (with 3,
  // the default, the last frame is tested against a velocity the first two observed).
  int agree_frames = 3;
  // A camera frame bit-identical to one received in the last this many seconds is refused
  // (a stuck or replayed buffer: a live sensor's noise never repeats a frame exactly); see
  // vision/frame_history.hpp. 0: no check.
  double repeated_frame_window_s = 10.0;
};

/// The consider parameters' 1-sigma prior (filter/state.hpp, cx::): how well the camera is
/// calibrated and the tanker modelled. Zero sigmas: not carried (the measurement's R alone).
/// Constants per flight but the pose bias, a first-order Gauss-Markov of pose_bias_tau_s (what
/// the airframe's deformation and the boom's motion leave in the fit changes with them).
struct ConsiderConfig {
  double boresight_sigma_rad = 0.0;  // per axis
  double focal_sigma = 0.0;
  double principal_point_sigma_px = 0.0;  // per axis
  double distortion_sigma = 0.0;          // fraction of the calibrated distortion
  double model_scale_sigma = 0.0;
  Vec6 pose_bias_sigma = Vec6::Zero();  // [m m m rad rad rad]
  double pose_bias_tau_s = 10.0;
  bool active() const {
    return boresight_sigma_rad > 0.0 || focal_sigma > 0.0 || principal_point_sigma_px > 0.0 ||
           distortion_sigma > 0.0 || model_scale_sigma > 0.0 ||
           (pose_bias_sigma.array() > 0.0).any();
  }
  /// The prior covariance (diagonal).
  MatC covariance() const;
};

struct FilterConfig {
  double filter_rate_hz = 10.0;  // covariance propagation rate (the INS runs at the IMU rate)
  // Relinearisations of a relative-pose update at most (iterated EKF; 1: the plain EKF update);
  // it stops as soon as the update is linear to 0.1 measurement sigma (ekf.cpp).
  int update_iterations = 5;
  // The second-order term of the lead's velocity rotation in the covariance (issue 20, s.4;
  // model.hpp lead_velocity_second_order_moment): off, the covariance is (3.20)'s first order
  // only and an acquisition's heading error of degrees leaves its along-track drift unmodelled.
  bool second_order_lead_velocity = true;
  LeadModelConfig lead;
  ins::ImuErrorModel imu;  // wing IMU (3.1)-(3.4); scale factors are not estimated
  InitialUncertainty initial;
  IntegrityConfig integrity;
  ConsiderConfig consider;
  CameraMount camera =
      CameraMount::from_boresight_rpy(Vec3(5.0, 0.0, 0.3), Vec3(0.0, 28.0 * geo::kDegToRad, 0.0));

  /// The 24x24 initial covariance: Table 4.2 for both aircraft, IMU bias sigmas.
  Mat24 initial_covariance() const;
  /// The 18 PSDs of w (3.19), the diagonal of Q.
  Vec18 noise_psd() const;
};

/// Read a `consider` mapping (every key optional; see config/filter.yaml).
ConsiderConfig load_consider_config(const io::ConfigNode& node);

/// Read an `integrity` mapping (every key required; see config/filter.yaml).
IntegrityConfig load_integrity_config(const io::ConfigNode& node);

/// Read a `filter` mapping (keys: see config/filter.yaml). Its `imu_preset` (a name such as
/// "hg1700" or a path) is resolved by ins::find_imu_preset in `config_dirs`, so one IMU preset
/// drives both the simulator and the filter. The `integrity` mapping is optional (absent:
/// IntegrityConfig's defaults), so configurations written before it existed still load.
FilterConfig load_filter_config(const io::ConfigNode& node,
                                const std::vector<std::string>& config_dirs);
/// Load a file whose top level has a `filter` mapping; presets are looked up in the file's
/// own directory first, then in `config_dirs`.
FilterConfig load_filter_config_file(const std::string& path,
                                     const std::vector<std::string>& config_dirs = {});

}  // namespace prenav::filter
