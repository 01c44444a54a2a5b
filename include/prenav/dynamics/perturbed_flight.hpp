#pragma once
// Truth motion for frames the estimator did not draw (issue 12): a tanker that moves with the
// statistics its model in the filter assumes, and a receiver that wanders about its formation
// point as a station-keeping autopilot does, in turbulence. Both are smooth (sums of
// sinusoids, dynamics/spectral_process.hpp) with exact derivatives, so the wing's ideal IMU
// (dynamics/truth.hpp) stays exact.
//
// The tanker (PerturbedFlight) is a LevelFlight plus, per the lead model (3.9)-(3.14):
//   v_x deviation   Gauss-Markov (sigma_vx, tau_vx)          along track
//   v_y, v_z        random walks of intensity psd_vy, psd_vz  (body)
//   roll, pitch     Gauss-Markov (sigma, tau) about the base's bank and 0
//   heading         the base's plus (g / V) sec^2(bank) int d_roll: the coordinated turn
// Attitude: C_L_n = Rz(psi) Ry(theta) Rx(phi) of those angles, n the base's NED frame.
// Position: the base's plus the integral of the velocity perturbation (linearised in the
// small angles: a heading deviation moves the tanker across track by V int d_psi), resolved in
// the base's track axes.
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/dynamics/rigid_trajectory.hpp>
#include <prenav/dynamics/spectral_process.hpp>

#include <Eigen/Core>

#include <memory>
#include <random>

namespace prenav::dynamics {

/// R(t) = Rz(a_z) Ry(a_y) Rx(a_x) of Euler angles a(t) (3-2-1), with dR/dt = R [omega x]:
/// omega and its derivative in the rotated frame, from a, a' and a''.
struct EulerMotion {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();
  Eigen::Vector3d omega_dot = Eigen::Vector3d::Zero();
};
EulerMotion euler_motion(const Eigen::Vector3d& a, const Eigen::Vector3d& a_dot,
                         const Eigen::Vector3d& a_ddot);

/// The tanker's motion statistics (those of filter::LeadModelConfig) and its band limit.
struct LeadMotionConfig {
  double sigma_vx_m_per_s = 0.5;
  double tau_vx_s = 60.0;
  double psd_vy_m2_per_s3 = 2.5e-3;
  double psd_vz_m2_per_s3 = 2.5e-3;
  double sigma_roll_rad = 0.5 * 3.14159265358979323846 / 180.0;
  double tau_roll_s = 10.0;
  double sigma_pitch_rad = 0.3 * 3.14159265358979323846 / 180.0;
  double tau_pitch_s = 10.0;
  double g_m_per_s2 = 9.80665;
  // No motion above this. The lead model's random walks have their increments at every
  // frequency; a band limit of b keeps about 1 - 2 / (pi b dt) of a dt-step's increment
  // variance, so the NIS can check Q at dt = 1 s only with b well above 1 / dt.
  double bandwidth_rad_per_s = 20.0;
  double span_s = 120.0;  // the random walks wander like one over this span
  int components = 24;    // sinusoids per process
};

class PerturbedFlight : public RigidTrajectory {
 public:
  /// The perturbations are drawn from `rng`.
  PerturbedFlight(std::shared_ptr<const LevelFlight> base, const LeadMotionConfig& config,
                  std::mt19937_64& rng);
  RigidMotion motion(double t_s) const override;

 private:
  std::shared_ptr<const LevelFlight> base_;
  double t0_s_, V_, heading0_rad_, turn_rate_, bank_rad_, k_heading_;
  Eigen::Matrix3d C_n0_e_;  // NED at the base's start
  SpectralProcess vx_, vy_, vz_, roll_, pitch_;
};

/// How the receiver wanders about its formation point (a formation's r_L) and in attitude
/// relative to the tanker: Gauss-Markov per axis (station keeping), plus turbulence (a
/// Gauss-Markov of short correlation). Sigmas 0: that part holds still.
struct WanderConfig {
  Eigen::Vector3d position_sigma_m = Eigen::Vector3d::Zero();  // lead axes x, y, z
  double position_tau_s = 8.0;
  Eigen::Vector3d attitude_sigma_rad = Eigen::Vector3d::Zero();  // roll, pitch, yaw rel. lead
  double attitude_tau_s = 4.0;
  double turbulence_position_sigma_m = 0.0;  // per axis
  double turbulence_attitude_sigma_rad = 0.0;
  double turbulence_tau_s = 0.3;
  double bandwidth_rad_per_s = 20.0;
  int components = 24;
  bool any() const {
    return (position_sigma_m.array() > 0.0).any() || (attitude_sigma_rad.array() > 0.0).any() ||
           turbulence_position_sigma_m > 0.0 || turbulence_attitude_sigma_rad > 0.0;
  }
};

/// The wander's processes, drawn from `rng`.
class Wander {
 public:
  Wander(const WanderConfig& config, std::mt19937_64& rng, double t0_s);
  /// The offset added to r_L and its derivatives.
  FormationOffset offset(double t_s) const;
  /// The wing's attitude relative to the lead, C_W_L, with its rates (in W).
  EulerMotion attitude(double t_s) const;

 private:
  SpectralProcess p_[3], a_[3];
};

}  // namespace prenav::dynamics
