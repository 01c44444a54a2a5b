#pragma once
// Truth trajectories: where an aircraft really is, and what an ideal IMU on it senses.
#include <prenav/ins/imu_sample.hpp>
#include <prenav/ins/nav_state.hpp>

#include <Eigen/Core>

namespace prenav::dynamics {

/// The full kinematic truth of one aircraft body frame b at time t.
struct BodyTruth {
  double t_s = 0.0;
  Eigen::Matrix3d C_b_e = Eigen::Matrix3d::Identity();
  Eigen::Vector3d v_eb_e = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_eb_e = Eigen::Vector3d::Zero();
  Eigen::Vector3d a_eb_e = Eigen::Vector3d::Zero();      // d/dt v_eb_e (m/s^2)
  Eigen::Vector3d omega_ib_b = Eigen::Vector3d::Zero();  // what an ideal gyro senses (rad/s)
  Eigen::Vector3d f_ib_b = Eigen::Vector3d::Zero();      // what an ideal accelerometer senses

  ins::NavState nav_state() const { return ins::NavState{t_s, C_b_e, v_eb_e, p_eb_e}; }
};

/// A smooth trajectory of one body frame, queried at any time.
class Trajectory {
 public:
  virtual ~Trajectory() = default;
  virtual BodyTruth at(double t_s) const = 0;
};

/// The ideal IMU increment over [t_s - dt_s, t_s]: omega_ib_b and f_ib_b integrated by
/// Gauss-Legendre quadrature of the truth (exact to far below sensor resolution for the
/// smooth trajectories here), so mechanizing it reproduces the truth.
ins::ImuSample ideal_imu(const Trajectory& trajectory, double t_s, double dt_s);

}  // namespace prenav::dynamics
