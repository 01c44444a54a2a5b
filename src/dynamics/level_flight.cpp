#include <prenav/dynamics/level_flight.hpp>
#include <prenav/geo/earth.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/geo/wgs84.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

using prenav::geo::kDegToRad;

namespace prenav::dynamics {

namespace {

struct Radii {
  double R_N_m;        // meridian radius of curvature
  double R_E_m;        // transverse radius of curvature
  double dR_N_dlat_m;  // d R_N / d lat (m/rad)
  double dR_E_dlat_m;  // d R_E / d lat (m/rad)
};

// R_E = a / sqrt(1 - e2 s^2), R_N = a (1 - e2) / (1 - e2 s^2)^(3/2); the derivatives follow.
Radii radii(double lat_rad) {
  const double s = std::sin(lat_rad);
  const double c = std::cos(lat_rad);
  const double den = 1.0 - geo::wgs84::e2 * s * s;
  Radii r{};
  r.R_N_m = geo::meridian_radius_m(lat_rad);
  r.R_E_m = geo::transverse_radius_m(lat_rad);
  r.dR_N_dlat_m = 3.0 * r.R_N_m * geo::wgs84::e2 * s * c / den;
  r.dR_E_dlat_m = r.R_E_m * geo::wgs84::e2 * s * c / den;
  return r;
}

}  // namespace

LevelFlight::LevelFlight(const LevelFlightConfig& config) : config_(config) {
  const double deg = kDegToRad;
  if (!(config.speed_m_per_s > 0.0) || !std::isfinite(config.speed_m_per_s)) {
    throw std::invalid_argument(
        fmt::format("LevelFlight: speed must be > 0, got {} m/s", config.speed_m_per_s));
  }
  if (!(config.duration_s > 0.0) || !std::isfinite(config.duration_s)) {
    throw std::invalid_argument(
        fmt::format("LevelFlight: duration must be > 0, got {} s", config.duration_s));
  }
  if (!(std::abs(config.bank_rad) < 80.0 * deg)) {
    throw std::invalid_argument(
        fmt::format("LevelFlight: |bank| must be < 80 deg, got {} deg", config.bank_rad / deg));
  }
  if (!(std::abs(config.lat_rad) <= 89.0 * deg)) {
    throw std::invalid_argument(fmt::format(
        "LevelFlight: |latitude| must be <= 89 deg (rhumb lines spiral into the poles), got {}",
        config.lat_rad / deg));
  }
  const geo::Vec3 p0_e = geo::lla_to_ecef(geo::Lla{config.lat_rad, config.lon_rad, config.h_m});
  const double g0 = geo::gravity_e(p0_e).norm();
  turn_rate_rad_per_s_ = g0 * std::tan(config.bank_rad) / config.speed_m_per_s;

  // Grid nodes t0 + k kStep_s, k in [-n_back, n_fwd], integrated outward from t0 both ways.
  const auto n_back = static_cast<long>(std::ceil(kMargin_s / kStep_s));
  const auto n_fwd = static_cast<long>(std::ceil((config.duration_s + kMargin_s) / kStep_s));
  t_first_s_ = config.t0_s - kStep_s * static_cast<double>(n_back);
  nodes_.assign(static_cast<std::size_t>(n_back + n_fwd + 1), Eigen::Vector2d::Zero());
  for (long k = 0; k < n_fwd; ++k) {
    const auto i = static_cast<std::size_t>(n_back + k);
    nodes_[i + 1] = rk4(config.t0_s + kStep_s * static_cast<double>(k), nodes_[i], kStep_s);
  }
  for (long k = 0; k < n_back; ++k) {
    const auto i = static_cast<std::size_t>(n_back - k);
    nodes_[i - 1] = rk4(config.t0_s - kStep_s * static_cast<double>(k), nodes_[i], -kStep_s);
  }
}

Eigen::Vector2d LevelFlight::rate(double t_s, const Eigen::Vector2d& dlatlon_rad) const {
  const double psi = config_.heading_rad + turn_rate_rad_per_s_ * (t_s - config_.t0_s);
  const double lat = config_.lat_rad + dlatlon_rad.x();
  const double V = config_.speed_m_per_s;
  const double h = config_.h_m;
  return Eigen::Vector2d(V * std::cos(psi) / (geo::meridian_radius_m(lat) + h),
                         V * std::sin(psi) / ((geo::transverse_radius_m(lat) + h) * std::cos(lat)));
}

Eigen::Vector2d LevelFlight::rk4(double t_s, const Eigen::Vector2d& y, double h_s) const {
  const Eigen::Vector2d k1 = rate(t_s, y);
  const Eigen::Vector2d k2 = rate(t_s + 0.5 * h_s, y + 0.5 * h_s * k1);
  const Eigen::Vector2d k3 = rate(t_s + 0.5 * h_s, y + 0.5 * h_s * k2);
  const Eigen::Vector2d k4 = rate(t_s + h_s, y + h_s * k3);
  return y + (h_s / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

RigidMotion LevelFlight::motion(double t_s) const {
  if (!(t_s >= t_begin_s() && t_s <= t_end_s())) {
    throw std::out_of_range(fmt::format("LevelFlight: t = {} s outside the trajectory [{}, {}] s",
                                        t_s, t_begin_s(), t_end_s()));
  }
  // One RK4 step from the nearest node (|step| <= kStep_s / 2).
  const double u = (t_s - t_first_s_) / kStep_s;
  const auto k = std::min(static_cast<std::size_t>(std::lround(u)), nodes_.size() - 1);
  const double t_k = t_first_s_ + kStep_s * static_cast<double>(k);
  const Eigen::Vector2d y = rk4(t_k, nodes_[k], t_s - t_k);

  const double lat = config_.lat_rad + y.x();
  const double lon = config_.lon_rad + y.y();
  const double h = config_.h_m;
  const double V = config_.speed_m_per_s;
  const double r = turn_rate_rad_per_s_;
  const double psi = config_.heading_rad + r * (t_s - config_.t0_s);
  const double sl = std::sin(lat);
  const double cl = std::cos(lat);

  // NED velocity and its derivative (constant speed, heading rate r).
  const geo::Vec3 v_n(V * std::cos(psi), V * std::sin(psi), 0.0);
  const geo::Vec3 v_dot_n(-V * r * std::sin(psi), V * r * std::cos(psi), 0.0);

  // Geodetic rates and their derivatives, from (R_N + h) lat' = v_N, (R_E + h) cos(lat) lon' = v_E.
  const Radii R = radii(lat);
  const double lat_dot = v_n.x() / (R.R_N_m + h);
  const double lon_dot = v_n.y() / ((R.R_E_m + h) * cl);
  const double lat_ddot = (v_dot_n.x() - R.dR_N_dlat_m * lat_dot * lat_dot) / (R.R_N_m + h);
  const double d_east_scale = (R.dR_E_dlat_m * cl - (R.R_E_m + h) * sl) * lat_dot;
  const double lon_ddot = (v_dot_n.y() - d_east_scale * lon_dot) / ((R.R_E_m + h) * cl);

  // Transport rate: dC_n_e/dt = C_n_e [omega_en_n x].
  const geo::Vec3 omega_en_n(lon_dot * cl, -lat_dot, -lon_dot * sl);
  const geo::Vec3 omega_dot_en_n(lon_ddot * cl - lon_dot * lat_dot * sl, -lat_ddot,
                                 -lon_ddot * sl - lon_dot * lat_dot * cl);

  const geo::Mat3 C_n_e = geo::C_n_e(lat, lon);
  const geo::Mat3 C_b_n = geo::euler_to_dcm(geo::Vec3(config_.bank_rad, 0.0, psi));
  const geo::Mat3 C_n_b = C_b_n.transpose();

  RigidMotion m;
  m.truth.t_s = t_s;
  m.truth.C_b_e = C_n_e * C_b_n;
  m.truth.p_eb_e = geo::lla_to_ecef(geo::Lla{lat, lon, h});
  m.truth.v_eb_e = C_n_e * v_n;
  m.truth.a_eb_e = C_n_e * (omega_en_n.cross(v_n) + v_dot_n);

  // C_b_n = Rz(psi) Rx(bank) with constant bank: dC_b_n/dt = [r e_z x] C_b_n, so
  // omega_nb_b = C_n_b r e_z, constant in b (its own cross product vanishes below).
  const geo::Vec3 omega_nb_b = C_n_b * geo::Vec3(0.0, 0.0, r);
  const geo::Vec3 omega_en_b = C_n_b * omega_en_n;
  m.omega_eb_b = omega_en_b + omega_nb_b;
  m.omega_dot_eb_b = -omega_nb_b.cross(omega_en_b) + C_n_b * omega_dot_en_n;
  complete_imu_truth(m.truth, m.omega_eb_b);
  return m;
}

}  // namespace prenav::dynamics
