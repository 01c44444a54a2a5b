#include <prenav/dynamics/rigid_trajectory.hpp>
#include <prenav/dynamics/truth.hpp>
#include <prenav/geo/earth.hpp>

#include <array>

namespace prenav::dynamics {

void complete_imu_truth(BodyTruth& truth, const Eigen::Vector3d& omega_eb_b) {
  const Eigen::Matrix3d C_e_b = truth.C_b_e.transpose();
  const Eigen::Vector3d omega_ie_e = geo::omega_ie_e();
  truth.omega_ib_b = C_e_b * omega_ie_e + omega_eb_b;  // (2.32)
  const Eigen::Vector3d f_ib_e =
      truth.a_eb_e + 2.0 * omega_ie_e.cross(truth.v_eb_e) - geo::gravity_e(truth.p_eb_e);  // (2.35)
  truth.f_ib_b = C_e_b * f_ib_e;
}

ins::ImuSample ideal_imu(const Trajectory& trajectory, double t_s, double dt_s) {
  // 4-point Gauss-Legendre on [t - dt, t]: exact for polynomials of degree 7; the truth rates
  // here vary on time scales of tens of seconds, so the error is ~ (dt / T)^8, far below 1e-15.
  // The integral of omega_ib_b is the rotation vector of the interval only while the rate's
  // direction is fixed; the difference (the coning term, ~ |omega x omega_dot| dt^3 / 12) is
  // ~1e-14 rad per 10 ms step for the 30 deg turn here, 1e-10 rad over a minute, and the
  // mechanization's own coning correction removes most of it.
  static constexpr std::array<double, 4> kNode = {-0.8611363115940526, -0.3399810435848563,
                                                  0.3399810435848563, 0.8611363115940526};
  static constexpr std::array<double, 4> kWeight = {0.3478548451374538, 0.6521451548625461,
                                                    0.6521451548625461, 0.3478548451374538};
  ins::ImuSample s;
  s.t_s = t_s;
  s.dt_s = dt_s;
  const double mid_s = t_s - 0.5 * dt_s;
  for (std::size_t i = 0; i < kNode.size(); ++i) {
    const BodyTruth b = trajectory.at(mid_s + 0.5 * dt_s * kNode[i]);
    s.dtheta_ib_b += (0.5 * dt_s * kWeight[i]) * b.omega_ib_b;
    s.dv_ib_b += (0.5 * dt_s * kWeight[i]) * b.f_ib_b;
  }
  return s;
}

}  // namespace prenav::dynamics
