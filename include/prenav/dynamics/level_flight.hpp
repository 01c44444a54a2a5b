#pragma once
// Level flight at constant height above the WGS-84 ellipsoid, constant ground speed (no wind)
// and zero pitch: straight and level (constant heading, i.e. a rhumb line) or a level turn at
// constant bank angle and constant turn rate g0 tan(bank) / V.
//
// Kinematics, exactly as the truth reports them: in the local NED frame n at (lat, lon),
//   v_eb_n = V [cos psi, sin psi, 0],  psi(t) = psi0 + r (t - t0),  C_b_n = Rz(psi) Rx(bank),
//   dlat/dt = v_N / (R_N + h),  dlon/dt = v_E / ((R_E + h) cos lat).
// Everything but lat(t), lon(t) is closed form in (lat, lon, psi). lat and lon come from RK4
// of the ODE above on a 0.05 s grid tabulated at construction, and a single RK4 step from the
// nearest grid node at each query; the RK4 local error at this step is below 1e-18 rad (the
// solution's fifth derivative is ~ V/R r^4), so lat(t), lon(t) satisfy the ODE to ~1e-15
// relative and p, v, a, C_b_e are mutually consistent far below a micrometre over an hour.
// The turn is "coordinated" in the usual flat-Earth sense (r = g0 tan(bank) / V with g0 the
// gravity magnitude at the start point); the small lateral specific force left by Earth
// rotation and transport rate is part of f_ib_b, which is exact for the motion described.
#include <prenav/dynamics/rigid_trajectory.hpp>
#include <prenav/geo/units.hpp>

#include <Eigen/Core>

#include <vector>

namespace prenav::dynamics {

struct LevelFlightConfig {
  double lat_rad = 39.78 * geo::kDegToRad;  // start point (at t0_s), near Dayton OH
  double lon_rad = -84.05 * geo::kDegToRad;
  double h_m = 7620.0;           // height above the ellipsoid, held (25,000 ft)
  double heading_rad = 0.0;      // true heading (= ground track, no wind) at t0_s
  double speed_m_per_s = 200.0;  // ground speed
  double bank_rad = 0.0;         // 0: straight and level; > 0 turns right
  double t0_s = 0.0;             // time at the start point
  double duration_s = 3600.0;    // defined on [t0 - 1 s, t0 + duration + 1 s]
};

class LevelFlight : public RigidTrajectory {
 public:
  /// Throws std::invalid_argument for a non-positive speed or duration, |bank| >= 80 deg or
  /// |lat| > 89 deg.
  explicit LevelFlight(const LevelFlightConfig& config);

  /// Throws std::out_of_range outside [t_begin_s(), t_end_s()].
  RigidMotion motion(double t_s) const override;

  const LevelFlightConfig& config() const { return config_; }
  double turn_rate_rad_per_s() const { return turn_rate_rad_per_s_; }
  double t_begin_s() const { return t_first_s_; }
  double t_end_s() const { return t_first_s_ + kStep_s * static_cast<double>(nodes_.size() - 1); }

 private:
  static constexpr double kStep_s = 0.05;
  static constexpr double kMargin_s = 1.0;

  Eigen::Vector2d rate(double t_s, const Eigen::Vector2d& dlatlon_rad) const;
  Eigen::Vector2d rk4(double t_s, const Eigen::Vector2d& y, double h_s) const;

  LevelFlightConfig config_;
  double turn_rate_rad_per_s_ = 0.0;
  double t_first_s_ = 0.0;
  std::vector<Eigen::Vector2d> nodes_;  // (lat - lat0, lon - lon0) at t_first_s_ + k kStep_s
};

}  // namespace prenav::dynamics
