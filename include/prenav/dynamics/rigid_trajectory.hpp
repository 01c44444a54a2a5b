#pragma once
// A trajectory that also reports the rotation of its body frame relative to the Earth and the
// derivative of that rate: what a second body moving relative to this one (the wing holding a
// position in the lead's frame) needs to compose its own exact truth.
#include <prenav/dynamics/truth.hpp>

#include <Eigen/Core>

namespace prenav::dynamics {

struct RigidMotion {
  BodyTruth truth;
  Eigen::Vector3d omega_eb_b = Eigen::Vector3d::Zero();      // dC_b_e/dt = C_b_e [omega_eb_b x]
  Eigen::Vector3d omega_dot_eb_b = Eigen::Vector3d::Zero();  // d/dt omega_eb_b (rad/s^2), in b
};

class RigidTrajectory : public Trajectory {
 public:
  virtual RigidMotion motion(double t_s) const = 0;
  BodyTruth at(double t_s) const override { return motion(t_s).truth; }
};

/// Fill in what an ideal IMU senses from the kinematics (C_b_e, v_eb_e, p_eb_e, a_eb_e) of
/// `truth` and omega_eb_b: omega_ib_b = C_e_b omega_ie_e + omega_eb_b (2.32) and
/// f_ib_b = C_e_b (a_eb_e + 2 Omega_ie_e v_eb_e - g_b_e(p_eb_e)) (2.35).
void complete_imu_truth(BodyTruth& truth, const Eigen::Vector3d& omega_eb_b);

}  // namespace prenav::dynamics
