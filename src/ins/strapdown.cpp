#include <prenav/geo/earth.hpp>
#include <prenav/geo/rotation.hpp>
#include <prenav/ins/strapdown.hpp>

#include <cmath>
#include <stdexcept>

namespace prenav::ins {

namespace {

// The previous sample may feed the coning/sculling/jerk terms only if it is the immediately
// preceding interval of the same length (those formulas assume equal contiguous intervals).
bool contiguous(const StrapdownHistory& history, const ImuSample& imu) {
  if (!history.valid) return false;
  const double tol_s = 1e-3 * imu.dt_s;
  return std::abs(history.dt_s - imu.dt_s) <= tol_s &&
         std::abs(history.t_s - (imu.t_s - imu.dt_s)) <= tol_s;
}

// Velocity increment of the interval resolved in its start body frame, beyond dv itself, for
// a constant rate: integral of exp([omega tau x]) f dtau - dv
//   = (1 - cos th)/th^2 dtheta x dv + (1 - sin(th)/th)/th^2 dtheta x (dtheta x dv).
// The usual 1/2 dtheta x dv alone drops the 1/6 second-order term, a systematic
// (omega dt)^2 f dt / 6 per step that grows into millimetres in a minute of manoeuvring.
Eigen::Vector3d rotation_correction(const Eigen::Vector3d& dtheta, const Eigen::Vector3d& dv) {
  const double th2 = dtheta.squaredNorm();
  double a;          // (1 - cos th)/th^2
  double b;          // (1 - sin(th)/th)/th^2
  if (th2 < 1e-4) {  // series; the dropped th^6 terms are < 1e-15 relative
    a = 0.5 - th2 / 24.0 + th2 * th2 / 720.0;
    b = 1.0 / 6.0 - th2 / 120.0 + th2 * th2 / 5040.0;
  } else {
    const double th = std::sqrt(th2);
    a = (1.0 - std::cos(th)) / th2;
    b = (1.0 - std::sin(th) / th) / th2;
  }
  const Eigen::Vector3d cross = dtheta.cross(dv);
  return a * cross + b * dtheta.cross(cross);
}

}  // namespace

void strapdown_step(NavState& state, StrapdownHistory& history, const ImuSample& imu) {
  using geo::Mat3;
  using geo::Vec3;
  const double dt = imu.dt_s;
  if (!(dt > 0.0)) throw std::invalid_argument("strapdown_step: ImuSample::dt_s must be > 0");
  const bool use_history = contiguous(history, imu);
  const Vec3& dtheta = imu.dtheta_ib_b;
  const Vec3& dv = imu.dv_ib_b;
  const Vec3 omega_ie_e = geo::omega_ie_e();

  // Attitude (2.32): rotation vector with the two-sample coning correction, exact exponential.
  Vec3 alpha = dtheta;
  Vec3 dv_b = dv + rotation_correction(dtheta, dv);
  if (use_history) {
    alpha += (1.0 / 12.0) * history.dtheta_ib_b.cross(dtheta);
    dv_b += (1.0 / 12.0) * (history.dtheta_ib_b.cross(dv) + history.dv_ib_b.cross(dtheta));
  }
  const Mat3 C_b_e0 = state.C_b_e;
  state.C_b_e = geo::exp_so3(-omega_ie_e * dt) * C_b_e0 * geo::exp_so3(alpha);

  // Specific-force increment in e: the start-of-interval body frame is rotated by the Earth
  // rotation over half the interval (first order in omega_ie dt ~ 1e-6 is exact enough).
  const Vec3 dv_f_e = geo::exp_so3(-0.5 * dt * omega_ie_e) * (C_b_e0 * dv_b);

  // Gravity (2.34) at the mid-interval position, extrapolated with the previous acceleration.
  const Vec3 v0 = state.v_eb_e;
  Vec3 p_mid = state.p_eb_e + 0.5 * dt * v0;
  if (use_history) p_mid += (0.125 * dt * dt / history.dt_s) * history.dv_eb_e;
  const Vec3 dv_nc = dv_f_e + geo::gravity_e(p_mid) * dt;  // all but Coriolis

  // Velocity (2.35) and position (2.36). Coriolis integrates to -2 omega_ie x (p+ - p); one
  // predictor pass suffices since the neglected term is (2 omega_ie dt)^2 ~ 1e-12 relative.
  Vec3 dp = (v0 + 0.5 * dv_nc) * dt;
  Vec3 dV = dv_nc - 2.0 * omega_ie_e.cross(dp);
  dp = (v0 + 0.5 * dV) * dt;
  if (use_history) {
    // Jerk term: for v quadratic in t the trapezoid overestimates the position change by
    // j dt^3 / 12, with j the change of the mean acceleration between the two intervals.
    const Vec3 jerk = (dV / dt - history.dv_eb_e / history.dt_s) / (0.5 * (dt + history.dt_s));
    dp -= (dt * dt * dt / 12.0) * jerk;
  }
  dV = dv_nc - 2.0 * omega_ie_e.cross(dp);

  state.v_eb_e = v0 + dV;
  state.p_eb_e += dp;
  state.t_s = imu.t_s;

  history.valid = true;
  history.t_s = imu.t_s;
  history.dt_s = dt;
  history.dtheta_ib_b = dtheta;
  history.dv_ib_b = dv;
  history.dv_eb_e = dV;
}

}  // namespace prenav::ins
