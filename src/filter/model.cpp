#include <prenav/filter/model.hpp>
#include <prenav/geo/earth.hpp>

#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/MatrixFunctions>

#include <cmath>

namespace prenav::filter {

void propagate_lead(LeadState& lead, const LeadModelConfig& model, double vx_ref_m_per_s,
                    double dt_s) {
  const double k_vx = std::exp(-dt_s / model.tau_vx_s);
  const double k_roll = std::exp(-dt_s / model.tau_roll_s);
  const double k_pitch = std::exp(-dt_s / model.tau_pitch_s);
  const double k_vx_mid = std::exp(-0.5 * dt_s / model.tau_vx_s);
  const double k_roll_mid = std::exp(-0.5 * dt_s / model.tau_roll_s);
  const double k_pitch_mid = std::exp(-0.5 * dt_s / model.tau_pitch_s);

  // The Gauss-Markov states at mid-interval and at the end, exactly (3.9), (3.12), (3.13).
  const Vec3 v0 = lead.v_L_L;
  const Vec3 rpy0 = lead.rpy_rad;
  Vec3 v_mid = v0;
  v_mid.x() = vx_ref_m_per_s + k_vx_mid * (v0.x() - vx_ref_m_per_s);
  Vec3 rpy_mid(k_roll_mid * rpy0.x(), k_pitch_mid * rpy0.y(), rpy0.z());
  // (3.14), midpoint rule.
  const double yaw_rate = model.g_m_per_s2 * std::tan(rpy_mid.x()) / v_mid.x();
  rpy_mid.z() = rpy0.z() + 0.5 * dt_s * yaw_rate;

  // (3.16): p' = C_nL_e C_L_nL v_L, midpoint rule with the NED frame at the midpoint.
  LeadState mid = lead;
  mid.p_L_e = lead.p_L_e + 0.5 * dt_s * lead.v_L_e();
  mid.rpy_rad = rpy_mid;
  mid.v_L_L = v_mid;
  lead.p_L_e += dt_s * mid.v_L_e();

  lead.v_L_L.x() = vx_ref_m_per_s + k_vx * (v0.x() - vx_ref_m_per_s);
  lead.rpy_rad.x() = k_roll * rpy0.x();
  lead.rpy_rad.y() = k_pitch * rpy0.y();
  lead.rpy_rad.z() = detail::wrap_pi(rpy0.z() + dt_s * yaw_rate);
  lead.t_s += dt_s;
}

void error_dynamics(const NominalState& x, const Vec3& f_ib_n, const FilterConfig& config, Mat24& F,
                    Mat24x18& G) {
  using geo::skew;
  const geo::Lla lla_W = geo::ecef_to_lla(x.wing.p_eb_e);
  const Mat3 C_n_e = geo::C_n_e(lla_W.lat_rad, lla_W.lon_rad);
  const Mat3 C_e_n = C_n_e.transpose();
  const Mat3 C_b_n = C_e_n * x.wing.C_b_e;
  const Mat3 T_W = detail::ned_rotation_per_metre(x.wing.p_eb_e);
  const Vec3 v_n = C_e_n * x.wing.v_eb_e;
  const Vec3 omega_ie_n = C_e_n * geo::omega_ie_e();
  // Transport rate of the resolving frame n (it follows the estimated wing): omega_en = T v.
  const Vec3 omega_en_n = T_W * v_n;
  const Mat3 I3 = Mat3::Identity();

  F.setZero();
  G.setZero();

  // ---- Wing, from the ECEF mechanization (2.32)-(2.36) with f = f_hat - da - w_a and
  // omega = omega_hat - db - w_b (biases estimated and removed). In ECEF, to first order,
  //   dp' = dv,  dv' = Gamma dp - 2 Omega_ie dv + [f x] psi - C_b_e (da + w_a),
  //   psi' = -Omega_ie psi + C_b_e (db + w_b),
  // which is (3.6)-(3.8) with the signs of our conventions (true - estimate; C_true =
  // exp(-[psi x]) C_hat); the thesis's a^b, b^b enter with the opposite sign because there
  // they are the sensor errors themselves, here the errors of the bias estimates. Resolving
  // in the moving frame n adds -[omega_en x] to each diagonal block (d/dt C_e_n = -[omega_en
  // x] C_e_n); the thesis's (3.6)-(3.8) omit it (it is ~3e-5 rad/s).
  F.block<3, 3>(ix::kPosW, ix::kPosW) = -skew(omega_en_n);
  F.block<3, 3>(ix::kPosW, ix::kVelW) = I3;
  F.block<3, 3>(ix::kVelW, ix::kPosW) = C_e_n * geo::gravity_gradient_e(x.wing.p_eb_e) * C_n_e;
  F.block<3, 3>(ix::kVelW, ix::kVelW) = -skew(2.0 * omega_ie_n + omega_en_n);
  F.block<3, 3>(ix::kVelW, ix::kAttW) = skew(f_ib_n);
  F.block<3, 3>(ix::kVelW, ix::kAccBias) = -C_b_n;
  F.block<3, 3>(ix::kAttW, ix::kAttW) = -skew(omega_ie_n + omega_en_n);
  F.block<3, 3>(ix::kAttW, ix::kGyroBias) = C_b_n;
  F.block<3, 3>(ix::kAccBias, ix::kAccBias) = -I3 / config.imu.accel_bias_time_constant_s;
  F.block<3, 3>(ix::kGyroBias, ix::kGyroBias) = -I3 / config.imu.gyro_bias_time_constant_s;

  G.block<3, 3>(ix::kVelW, wx::kAccNoise) = -C_b_n;
  G.block<3, 3>(ix::kAttW, wx::kGyroNoise) = C_b_n;
  G.block<3, 3>(ix::kAccBias, wx::kAccBiasDrive) = I3;
  G.block<3, 3>(ix::kGyroBias, wx::kGyroBiasDrive) = I3;

  // ---- Lead position (3.16), derived: p_L' = C_nL_e(p_L) C_L_nL(rpy) v_L. Perturbing each
  // factor (u = C_L_nL v_L, M: nL -> n, T_L, E_L as in state.hpp):
  //   dp_L' = -[omega_en x] dp_L - M [u x] T_L M^T dp_L + M C_L_nL dv_L - M [u x] E_L eps_L.
  // DEVIATION from the printed (3.16)/(3.20), which keep only C_L^n dv_L: the attitude term
  // -[u x] E_L is first order and large (a 1 deg heading error at 200 m/s moves the lead
  // 3.5 m/s sideways); the other two are the resolving frame's rotation and the lead's own
  // NED frame turning with its position (~1e-5 /s, kept because they are exact and free).
  const LeadModelConfig& lm = config.lead;
  const geo::Lla lla_L = geo::ecef_to_lla(x.lead.p_L_e);
  const Mat3 M = C_e_n * geo::C_n_e(lla_L.lat_rad, lla_L.lon_rad);
  const Mat3 C_L_nL = x.lead.C_L_nL();
  const Vec3 u = C_L_nL * x.lead.v_L_L;
  const Mat3 T_L = detail::ned_rotation_per_metre(x.lead.p_L_e);
  const Mat3 E_L = detail::euler_rate_matrix(x.lead.rpy_rad);
  F.block<3, 3>(ix::kPosL, ix::kPosL) = -skew(omega_en_n) - M * skew(u) * T_L * M.transpose();
  F.block<3, 3>(ix::kPosL, ix::kVelL) = M * C_L_nL;
  F.block<3, 3>(ix::kPosL, ix::kAttL) = -M * skew(u) * E_L;

  // ---- Lead body velocity (3.15): only v_x has the Gauss-Markov decay (3.9)-(3.11).
  F(ix::kVelL, ix::kVelL) = -1.0 / lm.tau_vx_s;
  G.block<3, 3>(ix::kVelL, wx::kLeadVel) = I3;

  // ---- Lead attitude (3.17): roll and pitch decay (3.12)-(3.13); the heading rate
  // g tan(phi) / v_x (3.14) gives d/dphi = g / (v_x cos^2 phi), d/dv_x = -g tan(phi) / v_x^2.
  const double phi = x.lead.rpy_rad.x();
  const double vx = x.lead.v_L_L.x();
  const double cphi = std::cos(phi);
  F(ix::kAttL + 0, ix::kAttL + 0) = -1.0 / lm.tau_roll_s;
  F(ix::kAttL + 1, ix::kAttL + 1) = -1.0 / lm.tau_pitch_s;
  F(ix::kAttL + 2, ix::kAttL + 0) = lm.g_m_per_s2 / (vx * cphi * cphi);
  F(ix::kAttL + 2, ix::kVelL + 0) = -lm.g_m_per_s2 * std::tan(phi) / (vx * vx);
  // G_1 of (3.21): no noise on the heading.
  G(ix::kAttL + 0, wx::kLeadAtt + 0) = 1.0;
  G(ix::kAttL + 1, wx::kLeadAtt + 1) = 1.0;
}

Mat3 lead_velocity_second_order_moment(const NominalState& x, const Mat3& P_att_L) {
  const geo::Lla lla_L = geo::ecef_to_lla(x.lead.p_L_e);
  const geo::Lla lla_W = geo::ecef_to_lla(x.wing.p_eb_e);
  // nL -> n (the wing's NED, where the lead position error is resolved), as in error_dynamics.
  const Mat3 M = geo::C_n_e(lla_W.lat_rad, lla_W.lon_rad).transpose() *
                 geo::C_n_e(lla_L.lat_rad, lla_L.lon_rad);
  const Mat3 E_L = detail::euler_rate_matrix(x.lead.rpy_rad);
  const Vec3 u = x.lead.C_L_nL() * x.lead.v_L_L;
  Mat3 S = E_L * P_att_L * E_L.transpose();
  S = 0.5 * (S + S.transpose()).eval();
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(S);
  const Vec3 sd = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  const Mat3 A = eig.eigenvectors() * sd.asDiagonal();  // phi = A xi, xi ~ N(0, I)
  // Gauss-Hermite (probabilists'), 3 nodes: -sqrt 3, 0, sqrt 3 with weights 1/6, 2/3, 1/6.
  const double node[3] = {-std::sqrt(3.0), 0.0, std::sqrt(3.0)};
  const double weight[3] = {1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0};
  Mat3 m = Mat3::Zero();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      for (int k = 0; k < 3; ++k) {
        const Vec3 phi = A * Vec3(node[i], node[j], node[k]);
        const Vec3 a = 0.5 * (phi * phi.dot(u) - phi.squaredNorm() * u);  // 1/2 [phi x]^2 u
        m.noalias() += weight[i] * weight[j] * weight[k] * (a * a.transpose());
      }
    }
  }
  return M * m * M.transpose();
}

void van_loan(const Mat24& F, const Mat24x18& G, const Vec18& q_psd, double dt_s, Mat24& Phi,
              Mat24& Qd) {
  using Mat48 = Eigen::Matrix<double, 2 * kStateDim, 2 * kStateDim>;
  Mat48 A;
  A.topLeftCorner<kStateDim, kStateDim>() = -F * dt_s;
  A.topRightCorner<kStateDim, kStateDim>().noalias() =
      (G * q_psd.asDiagonal() * G.transpose()) * dt_s;
  A.bottomLeftCorner<kStateDim, kStateDim>().setZero();
  A.bottomRightCorner<kStateDim, kStateDim>() = F.transpose() * dt_s;
  const Mat48 B = A.exp();  // (2.6)
  Phi = B.bottomRightCorner<kStateDim, kStateDim>().transpose();
  Qd.noalias() = Phi * B.topRightCorner<kStateDim, kStateDim>();  // (2.7)
  Qd = 0.5 * (Qd + Qd.transpose()).eval();
}

}  // namespace prenav::filter
