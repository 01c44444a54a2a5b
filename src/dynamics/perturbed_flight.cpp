#include <prenav/dynamics/perturbed_flight.hpp>
#include <prenav/geo/earth.hpp>
#include <prenav/geo/rotation.hpp>

#include <cmath>
#include <stdexcept>

namespace prenav::dynamics {

EulerMotion euler_motion(const Eigen::Vector3d& a, const Eigen::Vector3d& a1,
                         const Eigen::Vector3d& a2) {
  const double sf = std::sin(a.x()), cf = std::cos(a.x());
  const double st = std::sin(a.y()), ct = std::cos(a.y());
  const double fd = a1.x(), td = a1.y(), pd = a1.z();
  const double fdd = a2.x(), tdd = a2.y(), pdd = a2.z();
  EulerMotion m;
  m.R = geo::euler_to_dcm(a);
  // Body rates of R = Rz(psi) Ry(theta) Rx(phi), and their derivatives.
  m.omega = Eigen::Vector3d(fd - pd * st, td * cf + pd * sf * ct, -td * sf + pd * cf * ct);
  m.omega_dot = Eigen::Vector3d(
      fdd - pdd * st - pd * td * ct,
      tdd * cf - td * fd * sf + pdd * sf * ct + pd * fd * cf * ct - pd * td * sf * st,
      -tdd * sf - td * fd * cf + pdd * cf * ct - pd * fd * sf * ct - pd * td * cf * st);
  return m;
}

PerturbedFlight::PerturbedFlight(std::shared_ptr<const LevelFlight> base, const LeadMotionConfig& c,
                                 std::mt19937_64& rng)
    : base_(std::move(base)) {
  if (!base_) throw std::invalid_argument("PerturbedFlight: null base trajectory");
  const LevelFlightConfig& b = base_->config();
  t0_s_ = b.t0_s;
  V_ = b.speed_m_per_s;
  heading0_rad_ = b.heading_rad;
  turn_rate_ = base_->turn_rate_rad_per_s();
  bank_rad_ = b.bank_rad;
  // The heading rate g tan(phi) / V about the base's bank: (g / V) sec^2(phi0) d_phi.
  k_heading_ = c.g_m_per_s2 / (V_ * std::cos(bank_rad_) * std::cos(bank_rad_));
  C_n0_e_ = geo::C_n_e(b.lat_rad, b.lon_rad);
  const double w_max = c.bandwidth_rad_per_s;
  const double w_min = 0.1 / c.span_s;
  const int n = c.components;
  vx_ = SpectralProcess::gauss_markov(c.sigma_vx_m_per_s, c.tau_vx_s, w_max, n, rng, t0_s_);
  vy_ = SpectralProcess::random_walk(c.psd_vy_m2_per_s3, w_min, w_max, n, rng, t0_s_);
  vz_ = SpectralProcess::random_walk(c.psd_vz_m2_per_s3, w_min, w_max, n, rng, t0_s_);
  roll_ = SpectralProcess::gauss_markov(c.sigma_roll_rad, c.tau_roll_s, w_max, n, rng, t0_s_);
  pitch_ = SpectralProcess::gauss_markov(c.sigma_pitch_rad, c.tau_pitch_s, w_max, n, rng, t0_s_);
}

RigidMotion PerturbedFlight::motion(double t_s) const {
  const RigidMotion B = base_->motion(t_s);
  // Velocity perturbations start at 0 (a random walk from the start; the Gauss-Markov v_x
  // deviation as drawn).
  const Eigen::Vector4d vx = vx_.with_integral(t_s);  // [int, x, x', x'']
  Eigen::Vector4d vy = vy_.with_integral(t_s);
  Eigen::Vector4d vz = vz_.with_integral(t_s);
  const Eigen::Vector3d vy0 = vy_.value(t0_s_), vz0 = vz_.value(t0_s_);
  vy(0) -= vy0(0) * (t_s - t0_s_);
  vy(1) -= vy0(0);
  vz(0) -= vz0(0) * (t_s - t0_s_);
  vz(1) -= vz0(0);
  const Eigen::Vector4d roll = roll_.with_double_integral(t_s);  // [int int, int, x, x']
  const Eigen::Vector3d roll3 = roll_.value(t_s);                // [x, x', x'']
  const Eigen::Vector4d pitch = pitch_.with_integral(t_s);       // [int, x, x', x'']

  // Heading deviation d_psi = k int d_phi; the across-track motion V int d_psi.
  const double dpsi = k_heading_ * roll(1), dpsi1 = k_heading_ * roll3(0),
               dpsi2 = k_heading_ * roll3(1);
  // Track-axes perturbation q and its derivatives (x along the base's heading, z down).
  const Eigen::Vector3d q(vx(0), vy(0) + V_ * k_heading_ * roll(0), vz(0) - V_ * pitch(0));
  const Eigen::Vector3d q1(vx(1), vy(1) + V_ * dpsi, vz(1) - V_ * pitch(1));
  const Eigen::Vector3d q2(vx(2), vy(2) + V_ * dpsi1, vz(2) - V_ * pitch(2));
  // Track axes: the start's NED turned by the base's heading (rate Omega about down).
  const double psi_b = heading0_rad_ + turn_rate_ * (t_s - t0_s_);
  const Eigen::Matrix3d A = C_n0_e_ * geo::euler_to_dcm(Eigen::Vector3d(0.0, 0.0, psi_b));
  const Eigen::Vector3d W(0.0, 0.0, turn_rate_);

  RigidMotion m;
  m.truth.t_s = t_s;
  m.truth.p_eb_e = B.truth.p_eb_e + A * q;
  m.truth.v_eb_e = B.truth.v_eb_e + A * (q1 + W.cross(q));
  m.truth.a_eb_e = B.truth.a_eb_e + A * (q2 + 2.0 * W.cross(q1) + W.cross(W.cross(q)));

  // Attitude: C_L_n = Euler(bank + d_phi, d_theta, psi_b + d_psi) in the base's NED frame n,
  // which turns with the base's transport rate omega_en.
  const Eigen::Matrix3d C_b_n = geo::euler_to_dcm(Eigen::Vector3d(bank_rad_, 0.0, psi_b));
  const Eigen::Matrix3d C_n_e = B.truth.C_b_e * C_b_n.transpose();
  const Eigen::Vector3d omega_nb_b = C_b_n.transpose() * W;
  const Eigen::Vector3d omega_en_n = C_b_n * (B.omega_eb_b - omega_nb_b);
  const Eigen::Vector3d omega_dot_en_n =
      C_b_n * (B.omega_dot_eb_b + omega_nb_b.cross(C_b_n.transpose() * omega_en_n));
  const EulerMotion e = euler_motion(Eigen::Vector3d(bank_rad_ + roll3(0), pitch(1), psi_b + dpsi),
                                     Eigen::Vector3d(roll3(1), pitch(2), turn_rate_ + dpsi1),
                                     Eigen::Vector3d(roll3(2), pitch(3), dpsi2));
  const Eigen::Matrix3d C_n_L = e.R.transpose();
  const Eigen::Vector3d w_en_L = C_n_L * omega_en_n;
  m.truth.C_b_e = C_n_e * e.R;
  m.omega_eb_b = w_en_L + e.omega;
  m.omega_dot_eb_b = -e.omega.cross(w_en_L) + C_n_L * omega_dot_en_n + e.omega_dot;
  complete_imu_truth(m.truth, m.omega_eb_b);
  return m;
}

Wander::Wander(const WanderConfig& c, std::mt19937_64& rng, double t0_s) {
  for (int k = 0; k < 3; ++k) {
    p_[k] = SpectralProcess::gauss_markov(c.position_sigma_m(k), c.position_tau_s,
                                          c.bandwidth_rad_per_s, c.components, rng, t0_s);
    p_[k] += SpectralProcess::gauss_markov(c.turbulence_position_sigma_m, c.turbulence_tau_s,
                                           c.bandwidth_rad_per_s, c.components, rng, t0_s);
    a_[k] = SpectralProcess::gauss_markov(c.attitude_sigma_rad(k), c.attitude_tau_s,
                                          c.bandwidth_rad_per_s, c.components, rng, t0_s);
    a_[k] += SpectralProcess::gauss_markov(c.turbulence_attitude_sigma_rad, c.turbulence_tau_s,
                                           c.bandwidth_rad_per_s, c.components, rng, t0_s);
  }
}

FormationOffset Wander::offset(double t_s) const {
  FormationOffset o;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d x = p_[k].value(t_s);
    o.r_L_m(k) = x(0);
    o.r_dot_L_m_per_s(k) = x(1);
    o.r_ddot_L_m_per_s2(k) = x(2);
  }
  return o;
}

EulerMotion Wander::attitude(double t_s) const {
  Eigen::Vector3d a, a1, a2;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d x = a_[k].value(t_s);
    a(k) = x(0);
    a1(k) = x(1);
    a2(k) = x(2);
  }
  return euler_motion(a, a1, a2);
}

}  // namespace prenav::dynamics
