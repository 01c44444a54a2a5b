#pragma once
// The relative-navigation EKF's state: the nominal (total) state and the 24-element error
// state of (3.18), the maps between them, and the measurement model (2.42)-(2.43) with its
// analytical Jacobian.
//
// Nominal state. The wing is kept as the mechanization keeps it (ins::NavState in ECEF) plus
// the estimated accelerometer and gyro biases, which are removed from every IMU sample before
// mechanizing. The lead is kept as the stochastic model of section 3.1.2 has it: position in
// ECEF, velocity in its own body frame L, and roll/pitch/yaw of C_L_nL, nL being the local NED
// frame at the lead's own position.
//
// Error state (3.18), every additive error TRUE MINUS ESTIMATE, x_true = x_hat (+) dx:
//   [0..3)   dp_W   wing position error, C_e_n (p_W_true - p_W_hat)
//   [3..6)   dv_W   wing velocity error, C_e_n (v_W_true - v_W_hat)
//   [6..9)   psi_W  wing attitude error: C_b_e_true = exp(-[psi^e x]) C_b_e_hat with
//                   psi^e = C_n_e psi, i.e. to first order C_b_n_true = (I - [psi x]) C_b_n_hat
//                   (the exact exponential form is used in both directions, so the feedback
//                   C_b_e_hat+ = exp(-[psi^e x]) C_b_e_hat is its exact inverse)
//   [9..12)  da_W   accelerometer bias error a_true - a_hat (body)
//   [12..15) db_W   gyro bias error b_true - b_hat (body)
//   [15..18) dp_L   lead position error, C_e_n (p_L_true - p_L_hat)
//   [18..21) dv_L   lead body-velocity error v_L_true - v_L_hat (in L)
//   [21..24) eps_L  lead Euler-angle error [dphi, dtheta, dpsi] = rpy_true - rpy_hat
// where n is the NED frame at the wing's ESTIMATED position (the thesis's single nav frame);
// it is a known function of the estimate, so resolving ECEF errors in it adds only transport-
// rate terms to the error dynamics (model.hpp), never error-dependent ones.
#include <prenav/geo/relative_pose.hpp>
#include <prenav/geo/rotation.hpp>
#include <prenav/ins/nav_state.hpp>

#include <Eigen/Core>

namespace prenav::filter {

using geo::Mat3;
using geo::Mat6;
using geo::Vec3;
using geo::Vec6;

inline constexpr int kStateDim = 24;
inline constexpr int kNoiseDim = 18;
inline constexpr int kMeasDim = 6;

// Consider parameters (Schmidt-Kalman): systematic errors of the camera and the model that the
// relative-pose measurements cannot separate from the pose, carried in the covariance but
// never estimated (their estimate stays 0). See ConsiderConfig.
using geo::kConsiderDim;
namespace cx = geo::cx;
using VecC = Eigen::Matrix<double, kConsiderDim, 1>;
using MatC = Eigen::Matrix<double, kConsiderDim, kConsiderDim>;
using Mat24xC = Eigen::Matrix<double, kStateDim, kConsiderDim>;
using geo::Mat6xC;

using Vec24 = Eigen::Matrix<double, kStateDim, 1>;
using Mat24 = Eigen::Matrix<double, kStateDim, kStateDim>;
using Mat24x18 = Eigen::Matrix<double, kStateDim, kNoiseDim>;
using Vec18 = Eigen::Matrix<double, kNoiseDim, 1>;
using Mat6x24 = Eigen::Matrix<double, kMeasDim, kStateDim>;
using Mat24x6 = Eigen::Matrix<double, kStateDim, kMeasDim>;

/// Offsets of the 3-blocks of the error state (3.18).
namespace ix {
inline constexpr int kPosW = 0;
inline constexpr int kVelW = 3;
inline constexpr int kAttW = 6;
inline constexpr int kAccBias = 9;
inline constexpr int kGyroBias = 12;
inline constexpr int kPosL = 15;
inline constexpr int kVelL = 18;
inline constexpr int kAttL = 21;
}  // namespace ix

/// Offsets of the 3-blocks of the white noise vector w (3.19).
namespace wx {
inline constexpr int kAccNoise = 0;       // w_a: accelerometer white noise (body)
inline constexpr int kGyroNoise = 3;      // w_b: gyro white noise (body)
inline constexpr int kAccBiasDrive = 6;   // drives the accelerometer bias Gauss-Markov (3.3)
inline constexpr int kGyroBiasDrive = 9;  // drives the gyro bias Gauss-Markov (3.4)
inline constexpr int kLeadVel = 12;       // w_vel^L of (3.9)-(3.11)
inline constexpr int kLeadAtt = 15;       // w_att^L = [w_phi, w_theta, 0] of (3.12)-(3.13)
}  // namespace wx

/// The lead's nominal state of the kinematic model (3.9)-(3.14).
struct LeadState {
  double t_s = 0.0;
  Vec3 p_L_e = Vec3::Zero();    // position of the lead's reference point, ECEF (m)
  Vec3 v_L_L = Vec3::Zero();    // velocity w.r.t. the Earth, resolved in L (m/s)
  Vec3 rpy_rad = Vec3::Zero();  // roll, pitch, yaw of C_L_nL (3-2-1)

  Mat3 C_L_nL() const;  // body -> NED at the lead
  Mat3 C_L_e() const;   // body -> ECEF
  Vec3 v_L_e() const;   // velocity resolved in ECEF
};

/// The lead state of a rigid body whose truth is (C_b_e, v_eb_e, p_eb_e).
LeadState lead_state_from(const ins::NavState& body);

/// The whole nominal state.
struct NominalState {
  ins::NavState wing;
  Vec3 accel_bias_b = Vec3::Zero();  // estimated accelerometer bias (m/s^2)
  Vec3 gyro_bias_b = Vec3::Zero();   // estimated gyro bias (rad/s)
  LeadState lead;
};

/// The nominal state of two rigid bodies' truths (zero bias estimates), the lead stamped with
/// the wing's time.
NominalState nominal_from(const ins::NavState& wing, const ins::NavState& lead);

/// x (+) dx: the nominal moved by an error-state vector (the feedback after an update).
NominalState boxplus(const NominalState& x, const Vec24& dx);
/// The dx with boxplus(estimate, dx) == truth, exactly (this is how errors are scored).
Vec24 boxminus(const NominalState& truth, const NominalState& estimate);

/// The camera on the wing: lever arm p_c^W of (2.42) and mount rotation C_W^c (2.42)-(2.43).
struct CameraMount {
  Vec3 p_c_W_m = Vec3::Zero();    // camera centre in the wing body frame (m)
  Mat3 C_W_c = Mat3::Identity();  // wing body -> camera

  /// A mount from the lever arm and the roll/pitch/yaw (3-2-1, relative to the wing body)
  /// of the camera's "boresight frame" a (x along the optical axis, y right, z down): pitch
  /// +28 deg points the optical axis 28 deg above the body x axis, as in the flight test
  /// (section 2.9.2). Camera axes are x right = a_y, y down = a_z, z optical axis = a_x.
  static CameraMount from_boresight_rpy(const Vec3& p_c_W_m, const Vec3& rpy_rad);
};

/// The pose of the lead in the camera frame: s^c (2.42) and C_L^c (2.43).
geo::RelativePose relative_pose(const ins::NavState& wing, const LeadState& lead,
                                const CameraMount& camera);

/// Analytical Jacobian of the measurement (2.42)-(2.43) w.r.t. the error state, in the
/// perturbation coordinates of geo::RelativePose: h(x (+) dx) = h(x) [+] H dx + O(dx^2).
Mat6x24 measurement_jacobian(const NominalState& x, const CameraMount& camera);

/// The relative pose of the lead w.r.t. the wing body (no camera): position of the lead's
/// reference point relative to the wing's, and C_L_W, resolved in the wing body frame (W) and
/// in the NED frame at the wing (n).
struct RelativeNavSolution {
  double t_s = 0.0;
  Vec3 p_LW_W_m = Vec3::Zero();     // C_e_W (p_L_e - p_W_e)
  Mat3 C_L_W = Mat3::Identity();    // lead body -> wing body
  Vec3 p_LW_n_m = Vec3::Zero();     // C_e_n (p_L_e - p_W_e)
  Mat3 C_L_n = Mat3::Identity();    // lead body -> NED at the wing
  Vec3 rpy_L_n_rad = Vec3::Zero();  // Euler angles of C_L_n
  /// Covariances of the 6-vectors [dp; dphi] with p_true = p + dp and
  /// C_true = exp([dphi x]) C (dphi resolved in W, resp. n).
  Mat6 cov_W = Mat6::Zero();
  Mat6 cov_n = Mat6::Zero();
};

/// The relative pose (without covariances) of a nominal state.
RelativeNavSolution relative_solution(const NominalState& x);
/// Jacobians of the 6-vector relative-pose errors of relative_solution() w.r.t. dx.
Mat6x24 relative_jacobian_W(const NominalState& x);
Mat6x24 relative_jacobian_n(const NominalState& x);
/// The velocity of the lead relative to the wing over the Earth, resolved in W:
/// v_LW_W = C_e_W (v_L_e - v_W_e) (not d/dt p_LW_W, which adds the wing's rotation term).
Vec3 relative_velocity_W(const NominalState& x);
/// Its Jacobian w.r.t. dx (true minus estimate, as relative_jacobian_W).
Eigen::Matrix<double, 3, kStateDim> relative_velocity_jacobian_W(const NominalState& x);
/// The 6-vector error [dp; dphi] (W frame) of `estimate` w.r.t. `truth` (true minus estimate).
Vec6 relative_error_W(const RelativeNavSolution& truth, const RelativeNavSolution& estimate);

namespace detail {
/// E of the lead attitude: C_L_nL(rpy + d) = exp([(E d) x]) C_L_nL(rpy) to first order.
Mat3 euler_rate_matrix(const Vec3& rpy_rad);
/// T at p_e: the NED frame at p + C_n_e dp^n is C_n_e exp([(T dp^n) x]) to first order.
Mat3 ned_rotation_per_metre(const Vec3& p_e);
/// Wrap an angle to (-pi, pi].
double wrap_pi(double a);
}  // namespace detail

}  // namespace prenav::filter
