#include <prenav/filter/state.hpp>
#include <prenav/geo/earth.hpp>
#include <prenav/geo/units.hpp>

#include <cmath>

using prenav::geo::kPi;

namespace prenav::filter {

namespace {

Mat3 C_n_e_at(const Vec3& p_e) {
  const geo::Lla lla = geo::ecef_to_lla(p_e);
  return geo::C_n_e(lla.lat_rad, lla.lon_rad);
}

// The frames and quantities that H, the relative Jacobians and F all need.
struct Geometry {
  Mat3 C_n_e;   // NED at the estimated wing position -> ECEF
  Mat3 C_nL_e;  // NED at the estimated lead position -> ECEF
  Mat3 M;       // nL -> n  (= C_e_n C_nL_e, identity to ~1e-6 rad at formation distances)
  Mat3 C_n_W;   // n -> wing body
  Vec3 r_n;     // C_e_n (p_L - p_W)
  Mat3 T_L;     // NED rotation per metre of lead displacement, in nL
  Mat3 E_L;     // Euler-rate matrix of the lead attitude (in nL)
};

Geometry geometry(const NominalState& x) {
  Geometry g;
  g.C_n_e = C_n_e_at(x.wing.p_eb_e);
  g.C_nL_e = C_n_e_at(x.lead.p_L_e);
  g.M = g.C_n_e.transpose() * g.C_nL_e;
  g.C_n_W = (g.C_n_e.transpose() * x.wing.C_b_e).transpose();
  g.r_n = g.C_n_e.transpose() * (x.lead.p_L_e - x.wing.p_eb_e);
  g.T_L = detail::ned_rotation_per_metre(x.lead.p_L_e);
  g.E_L = detail::euler_rate_matrix(x.lead.rpy_rad);
  return g;
}

}  // namespace

namespace detail {

Mat3 euler_rate_matrix(const Vec3& rpy_rad) {
  // C = Rz(psi) Ry(theta) Rx(phi): dC/dpsi = [e3 x] C, dC/dtheta = [(Rz e2) x] C,
  // dC/dphi = [(Rz Ry e1) x] C, so the columns are Rz Ry e1, Rz e2, e3.
  const double th = rpy_rad.y();
  const double ps = rpy_rad.z();
  Mat3 E;
  E.col(0) = Vec3(std::cos(th) * std::cos(ps), std::cos(th) * std::sin(ps), -std::sin(th));
  E.col(1) = Vec3(-std::sin(ps), std::cos(ps), 0.0);
  E.col(2) = Vec3(0.0, 0.0, 1.0);
  return E;
}

Mat3 ned_rotation_per_metre(const Vec3& p_e) {
  // The NED frame turns with the position like omega_en^n = [dlon cos L, -dlat, -dlon sin L]
  // with dlat = dN / (R_N + h), dlon = dE / ((R_E + h) cos L).
  const geo::Lla lla = geo::ecef_to_lla(p_e);
  const double rn = geo::meridian_radius_m(lla.lat_rad) + lla.h_m;
  const double re = geo::transverse_radius_m(lla.lat_rad) + lla.h_m;
  Mat3 T = Mat3::Zero();
  T(0, 1) = 1.0 / re;
  T(1, 0) = -1.0 / rn;
  T(2, 1) = -std::tan(lla.lat_rad) / re;
  return T;
}

double wrap_pi(double a) {
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

}  // namespace detail

Mat3 LeadState::C_L_nL() const { return geo::euler_to_dcm(rpy_rad); }
Mat3 LeadState::C_L_e() const { return C_n_e_at(p_L_e) * C_L_nL(); }
Vec3 LeadState::v_L_e() const { return C_L_e() * v_L_L; }

LeadState lead_state_from(const ins::NavState& body) {
  LeadState lead;
  lead.t_s = body.t_s;
  lead.p_L_e = body.p_eb_e;
  lead.v_L_L = body.C_b_e.transpose() * body.v_eb_e;
  lead.rpy_rad = geo::dcm_to_euler(C_n_e_at(body.p_eb_e).transpose() * body.C_b_e);
  return lead;
}

NominalState nominal_from(const ins::NavState& wing, const ins::NavState& lead) {
  NominalState x;
  x.wing = wing;
  x.lead = lead_state_from(lead);
  x.lead.t_s = wing.t_s;
  return x;
}

NominalState boxplus(const NominalState& x, const Vec24& dx) {
  const Mat3 C_n_e = C_n_e_at(x.wing.p_eb_e);
  NominalState y = x;
  y.wing.p_eb_e += C_n_e * dx.segment<3>(ix::kPosW);
  y.wing.v_eb_e += C_n_e * dx.segment<3>(ix::kVelW);
  y.wing.C_b_e = geo::exp_so3(-(C_n_e * dx.segment<3>(ix::kAttW))) * x.wing.C_b_e;
  y.accel_bias_b += dx.segment<3>(ix::kAccBias);
  y.gyro_bias_b += dx.segment<3>(ix::kGyroBias);
  y.lead.p_L_e += C_n_e * dx.segment<3>(ix::kPosL);
  y.lead.v_L_L += dx.segment<3>(ix::kVelL);
  y.lead.rpy_rad += dx.segment<3>(ix::kAttL);
  y.lead.rpy_rad.z() = detail::wrap_pi(y.lead.rpy_rad.z());
  return y;
}

Vec24 boxminus(const NominalState& truth, const NominalState& estimate) {
  const Mat3 C_e_n = C_n_e_at(estimate.wing.p_eb_e).transpose();
  Vec24 dx;
  dx.segment<3>(ix::kPosW) = C_e_n * (truth.wing.p_eb_e - estimate.wing.p_eb_e);
  dx.segment<3>(ix::kVelW) = C_e_n * (truth.wing.v_eb_e - estimate.wing.v_eb_e);
  // C_true = exp(-[psi^e x]) C_hat  =>  psi^e = -log(C_true C_hat^T).
  dx.segment<3>(ix::kAttW) =
      -(C_e_n * geo::log_so3(truth.wing.C_b_e * estimate.wing.C_b_e.transpose()));
  dx.segment<3>(ix::kAccBias) = truth.accel_bias_b - estimate.accel_bias_b;
  dx.segment<3>(ix::kGyroBias) = truth.gyro_bias_b - estimate.gyro_bias_b;
  dx.segment<3>(ix::kPosL) = C_e_n * (truth.lead.p_L_e - estimate.lead.p_L_e);
  dx.segment<3>(ix::kVelL) = truth.lead.v_L_L - estimate.lead.v_L_L;
  Vec3 d_rpy = truth.lead.rpy_rad - estimate.lead.rpy_rad;
  d_rpy.z() = detail::wrap_pi(d_rpy.z());
  dx.segment<3>(ix::kAttL) = d_rpy;
  return dx;
}

CameraMount CameraMount::from_boresight_rpy(const Vec3& p_c_W_m, const Vec3& rpy_rad) {
  // C_a_W: boresight frame a -> body. C_c_a: camera x = a_y, y = a_z, z = a_x (columns are
  // the camera axes resolved in a).
  const Mat3 C_a_W = geo::euler_to_dcm(rpy_rad);
  Mat3 C_c_a;
  C_c_a << 0.0, 0.0, 1.0,  //
      1.0, 0.0, 0.0,       //
      0.0, 1.0, 0.0;
  CameraMount mount;
  mount.p_c_W_m = p_c_W_m;
  mount.C_W_c = (C_a_W * C_c_a).transpose();
  return mount;
}

geo::RelativePose relative_pose(const ins::NavState& wing, const LeadState& lead,
                                const CameraMount& camera) {
  const Mat3 C_e_W = wing.C_b_e.transpose();
  geo::RelativePose pose;
  // (2.42): C_n^W C_e^n = C_e^W, so the lead's offset goes to the body frame in one step.
  pose.s_c = camera.C_W_c * (C_e_W * (lead.p_L_e - wing.p_eb_e) - camera.p_c_W_m);
  // (2.43) with C_n^W C_L^n = C_e^W C_L^e (exact whichever NED frame one goes through).
  pose.C_L_c = camera.C_W_c * C_e_W * lead.C_L_e();
  return pose;
}

Mat6x24 measurement_jacobian(const NominalState& x, const CameraMount& camera) {
  // s = C_W^c [C_e^W exp([psi^e x]) (r^e + C_n_e (dp_L - dp_W)) - p_c^W]
  // C_L^c = C_W^c C_e^W exp([psi^e x]) C_nL_e exp([T dp_L^nL x]) exp([E eps x]) C_L^nL
  // With A = C_W^c C_n^W, B = A M (M: nL -> n), the perturbations are
  //   ds   = A (dp_L - dp_W) - A [r^n x] psi
  //   dphi = A psi + B T M^T dp_L + B E eps
  const Geometry g = geometry(x);
  const Mat3 A = camera.C_W_c * g.C_n_W;
  const Mat3 B = A * g.M;
  Mat6x24 H = Mat6x24::Zero();
  H.block<3, 3>(0, ix::kPosW) = -A;
  H.block<3, 3>(0, ix::kAttW) = -A * geo::skew(g.r_n);
  H.block<3, 3>(0, ix::kPosL) = A;
  H.block<3, 3>(3, ix::kAttW) = A;
  H.block<3, 3>(3, ix::kPosL) = B * g.T_L * g.M.transpose();
  H.block<3, 3>(3, ix::kAttL) = B * g.E_L;
  return H;
}

RelativeNavSolution relative_solution(const NominalState& x) {
  const Mat3 C_n_e = C_n_e_at(x.wing.p_eb_e);
  const Mat3 C_e_W = x.wing.C_b_e.transpose();
  const Vec3 r_e = x.lead.p_L_e - x.wing.p_eb_e;
  const Mat3 C_L_e = x.lead.C_L_e();
  RelativeNavSolution s;
  s.t_s = x.wing.t_s;
  s.p_LW_W_m = C_e_W * r_e;
  s.C_L_W = C_e_W * C_L_e;
  s.p_LW_n_m = C_n_e.transpose() * r_e;
  s.C_L_n = C_n_e.transpose() * C_L_e;
  s.rpy_L_n_rad = geo::dcm_to_euler(s.C_L_n);
  return s;
}

Mat6x24 relative_jacobian_W(const NominalState& x) {
  // As measurement_jacobian with the camera removed (C_W^c = I, p_c^W = 0).
  const Geometry g = geometry(x);
  const Mat3& A = g.C_n_W;
  const Mat3 B = A * g.M;
  Mat6x24 J = Mat6x24::Zero();
  J.block<3, 3>(0, ix::kPosW) = -A;
  J.block<3, 3>(0, ix::kAttW) = -A * geo::skew(g.r_n);
  J.block<3, 3>(0, ix::kPosL) = A;
  J.block<3, 3>(3, ix::kAttW) = A;
  J.block<3, 3>(3, ix::kPosL) = B * g.T_L * g.M.transpose();
  J.block<3, 3>(3, ix::kAttL) = B * g.E_L;
  return J;
}

Mat6x24 relative_jacobian_n(const NominalState& x) {
  // p_LW^n = C_e_n(p_W) (p_L - p_W): the wing's NED frame turns by T_W dp_W, so
  //   dp = dp_L - dp_W + [r^n x] T_W dp_W;
  // C_L^n = exp(-[T_W dp_W x]) C_e_n C_nL_e exp([T_L dp_L^nL x]) exp([E eps x]) C_L^nL:
  //   dphi = -T_W dp_W + M T_L M^T dp_L + M E eps.
  const Geometry g = geometry(x);
  const Mat3 T_W = detail::ned_rotation_per_metre(x.wing.p_eb_e);
  Mat6x24 J = Mat6x24::Zero();
  J.block<3, 3>(0, ix::kPosW) = -Mat3::Identity() + geo::skew(g.r_n) * T_W;
  J.block<3, 3>(0, ix::kPosL) = Mat3::Identity();
  J.block<3, 3>(3, ix::kPosW) = -T_W;
  J.block<3, 3>(3, ix::kPosL) = g.M * g.T_L * g.M.transpose();
  J.block<3, 3>(3, ix::kAttL) = g.M * g.E_L;
  return J;
}

Vec3 relative_velocity_W(const NominalState& x) {
  return x.wing.C_b_e.transpose() * (x.lead.v_L_e() - x.wing.v_eb_e);
}

Eigen::Matrix<double, 3, kStateDim> relative_velocity_jacobian_W(const NominalState& x) {
  // v = C_e^W exp([psi^e x]) (C_nL_e exp([T dp_L^nL x]) exp([E eps x]) C_L^nL v_L^L
  //                            - v_W^e - C_n_e dv_W) + C_L^W dv_L (to first order), so with
  // u = v_L - v_W and v_L, both resolved in n, and v_L^nL in nL:
  //   dv = -C_n^W dv_W - C_n^W [u^n x] psi + C_L^W dv_L
  //        - C_n^W M [v_L^nL x] (T M^T dp_L + E eps)
  const Geometry g = geometry(x);
  const Vec3 v_L_e = x.lead.v_L_e();
  const Vec3 u_n = g.C_n_e.transpose() * (v_L_e - x.wing.v_eb_e);
  const Vec3 v_L_nL = g.C_nL_e.transpose() * v_L_e;
  const Mat3 C_L_W = x.wing.C_b_e.transpose() * x.lead.C_L_e();
  const Mat3 V = -g.C_n_W * g.M * geo::skew(v_L_nL);
  Eigen::Matrix<double, 3, kStateDim> J = Eigen::Matrix<double, 3, kStateDim>::Zero();
  J.block<3, 3>(0, ix::kVelW) = -g.C_n_W;
  J.block<3, 3>(0, ix::kAttW) = -g.C_n_W * geo::skew(u_n);
  J.block<3, 3>(0, ix::kVelL) = C_L_W;
  J.block<3, 3>(0, ix::kPosL) = V * g.T_L * g.M.transpose();
  J.block<3, 3>(0, ix::kAttL) = V * g.E_L;
  return J;
}

Vec6 relative_error_W(const RelativeNavSolution& truth, const RelativeNavSolution& estimate) {
  Vec6 e;
  e.head<3>() = truth.p_LW_W_m - estimate.p_LW_W_m;
  e.tail<3>() = geo::log_so3(truth.C_L_W * estimate.C_L_W.transpose());
  return e;
}

}  // namespace prenav::filter
