// LevelFlight truth: self-consistent kinematics (p, v, a, C_b_e, omega, omega_dot agree with
// each other's derivatives), the kinematics it claims (constant height, speed, heading or
// turn rate), closed forms where they exist, and the specific force a level aircraft feels.
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/geo/earth.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/geo/wgs84.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

using prenav::geo::kDegToRad;
using prenav::geo::kPi;

namespace prenav::dynamics {
namespace {
constexpr double kEps = std::numeric_limits<double>::epsilon();

LevelFlightConfig straight_config() {
  LevelFlightConfig c;
  c.lat_rad = 39.78 * kDegToRad;
  c.lon_rad = -84.05 * kDegToRad;
  c.h_m = 7620.0;
  c.heading_rad = 30.0 * kDegToRad;
  c.speed_m_per_s = 200.0;
  c.duration_s = 120.0;
  return c;
}

LevelFlightConfig turn_config() {
  LevelFlightConfig c = straight_config();
  c.heading_rad = 45.0 * kDegToRad;
  c.bank_rad = 30.0 * kDegToRad;
  return c;
}

// Largest rate at which the velocity direction turns in ECEF: the heading rate plus the
// transport rate (~V / R) plus a margin for Earth-rate terms.
double turn_bound_rad_per_s(const LevelFlight& f) {
  return std::abs(f.turn_rate_rad_per_s()) + 2.0 * f.config().speed_m_per_s / 6.3e6;
}

void expect_self_consistent(const LevelFlight& f, double t_s) {
  // Central differences with step h: truncation error h^2/6 |x'''|; with velocity of constant
  // magnitude V turning at <= w, |p'''| <= V w^2, |v'''| <= V w^3, |C'''| <= w^3 (factor 2 for
  // the variation of w). Rounding: ~4 eps |x| / h.
  const double h = 0.01;
  const double V = f.config().speed_m_per_s;
  const double w = turn_bound_rad_per_s(f);
  const RigidMotion m = f.motion(t_s);
  const RigidMotion mp = f.motion(t_s + h);
  const RigidMotion mm = f.motion(t_s - h);

  const Eigen::Vector3d v_num = (mp.truth.p_eb_e - mm.truth.p_eb_e) / (2 * h);
  const double tol_v = h * h / 6 * 2 * V * w * w + 4 * kEps * m.truth.p_eb_e.norm() / h;
  EXPECT_LT((v_num - m.truth.v_eb_e).norm(), tol_v) << "t = " << t_s;

  const Eigen::Vector3d a_num = (mp.truth.v_eb_e - mm.truth.v_eb_e) / (2 * h);
  const double tol_a = h * h / 6 * 2 * V * w * w * w + 4 * kEps * V / h;
  EXPECT_LT((a_num - m.truth.a_eb_e).norm(), tol_a) << "t = " << t_s;

  // dC_b_e/dt = C_b_e [omega_eb_b x], with omega_eb_b taken from what the gyro senses
  // (omega_ib_b - C_e_b omega_ie_e), so this also checks the IMU truth.
  const Eigen::Vector3d omega_eb_b =
      m.truth.omega_ib_b - m.truth.C_b_e.transpose() * geo::omega_ie_e();
  EXPECT_LT((omega_eb_b - m.omega_eb_b).norm(), 1e-18 + 4 * kEps * m.truth.omega_ib_b.norm());
  const Eigen::Matrix3d C_dot_num = (mp.truth.C_b_e - mm.truth.C_b_e) / (2 * h);
  const Eigen::Matrix3d C_dot = m.truth.C_b_e * geo::skew(omega_eb_b);
  EXPECT_LT((C_dot_num - C_dot).norm(), h * h / 6 * 2 * w * w * w + 8 * kEps / h) << "t = " << t_s;

  // omega_dot_eb_b: omega_eb_b's transport part (~V/R) turns at <= w in b.
  const Eigen::Vector3d wdot_num = (mp.omega_eb_b - mm.omega_eb_b) / (2 * h);
  const double tol_wdot = h * h / 6 * 2 * (V / 6.3e6) * w * w * w + 4 * kEps * w / h;
  EXPECT_LT((wdot_num - m.omega_dot_eb_b).norm(), tol_wdot) << "t = " << t_s;
}

TEST(LevelFlight, StraightTruthIsSelfConsistent) {
  const LevelFlight f(straight_config());
  EXPECT_EQ(f.turn_rate_rad_per_s(), 0.0);
  for (double t : {-0.5, 0.0, 0.025, 17.3, 59.99, 119.0}) expect_self_consistent(f, t);
}

TEST(LevelFlight, TurnTruthIsSelfConsistent) {
  const LevelFlight f(turn_config());
  for (double t : {-0.5, 0.0, 0.025, 17.3, 59.99, 119.0}) expect_self_consistent(f, t);
}

// The kinematics claimed: height, ground speed and pitch held, heading psi0 + r t, bank held.
void expect_level_kinematics(const LevelFlight& f) {
  const LevelFlightConfig& c = f.config();
  for (double t = 0.0; t <= c.duration_s; t += 7.7) {
    const BodyTruth b = f.at(t);
    const geo::Lla lla = geo::ecef_to_lla(b.p_eb_e);
    // ecef_to_lla is exact to < 1e-6 m; positions are rounded at ~1e-9 m.
    EXPECT_NEAR(lla.h_m, c.h_m, 1e-6) << "t = " << t;
    const Eigen::Matrix3d C_e_n = geo::C_e_n(lla.lat_rad, lla.lon_rad);
    const Eigen::Vector3d v_n = C_e_n * b.v_eb_e;
    const double psi = c.heading_rad + f.turn_rate_rad_per_s() * (t - c.t0_s);
    // Velocity rounding ~ eps V; the NED frame from the recovered lat/lon is exact to
    // ~1e-6 m / R ~ 2e-13 rad, i.e. 4e-11 m/s at 200 m/s.
    EXPECT_NEAR(v_n.x(), c.speed_m_per_s * std::cos(psi), 1e-9);
    EXPECT_NEAR(v_n.y(), c.speed_m_per_s * std::sin(psi), 1e-9);
    EXPECT_NEAR(v_n.z(), 0.0, 1e-9);
    const Eigen::Vector3d rpy = geo::dcm_to_euler(C_e_n * b.C_b_e);
    EXPECT_NEAR(rpy.x(), c.bank_rad, 1e-12);
    EXPECT_NEAR(rpy.y(), 0.0, 1e-12);
    EXPECT_NEAR(std::remainder(rpy.z() - psi, 2 * kPi), 0.0, 1e-12);
  }
}

TEST(LevelFlight, StraightHoldsHeightSpeedAndHeading) {
  expect_level_kinematics(LevelFlight(straight_config()));
}

TEST(LevelFlight, TurnHoldsHeightSpeedBankAndTurnRate) {
  const LevelFlight f(turn_config());
  // r = g0 tan(bank) / V with g0 the gravity magnitude at the start point.
  const LevelFlightConfig& c = f.config();
  const double g0 = geo::gravity_e(geo::lla_to_ecef({c.lat_rad, c.lon_rad, c.h_m})).norm();
  EXPECT_NEAR(f.turn_rate_rad_per_s(), g0 * std::tan(c.bank_rad) / c.speed_m_per_s, 1e-15);
  expect_level_kinematics(f);
}

TEST(LevelFlight, DueNorthFollowsTheMeridianArc) {
  // Heading north, lon is constant and the distance flown V t equals the meridian arc at
  // height h, integral of (R_N(lat) + h) dlat (composite Simpson here, independent of the RK4
  // grid, converged to < 1e-9 m at 4000 panels). An hour of flight: the accumulated ODE error
  // must stay below a micrometre.
  LevelFlightConfig c = straight_config();
  c.heading_rad = 0.0;
  c.duration_s = 3600.0;
  const LevelFlight f(c);
  const double T = 3600.0;
  const geo::Lla lla = geo::ecef_to_lla(f.at(T).p_eb_e);
  EXPECT_NEAR(lla.lon_rad, c.lon_rad, 1e-15);
  const int n = 4000;
  const double dlat = (lla.lat_rad - c.lat_rad) / n;
  double arc_m = 0.0;
  for (int i = 0; i < n; ++i) {
    const double a = c.lat_rad + i * dlat;
    arc_m += dlat / 6 *
             (geo::meridian_radius_m(a) + 4 * geo::meridian_radius_m(a + dlat / 2) +
              geo::meridian_radius_m(a + dlat) + 6 * c.h_m);
  }
  // ecef_to_lla resolves latitude to < 1e-6 m.
  EXPECT_NEAR(arc_m, c.speed_m_per_s * T, 2e-6);
}

TEST(LevelFlight, DueEastOnTheEquatorIsACircle) {
  // On the equator heading east the track is the circle of radius a + h: lon = V t / (a + h).
  LevelFlightConfig c = straight_config();
  c.lat_rad = 0.0;
  c.lon_rad = 0.0;
  c.heading_rad = 90.0 * kDegToRad;
  c.duration_s = 3600.0;
  const LevelFlight f(c);
  for (double t : {60.0, 3600.0}) {
    const geo::Lla lla = geo::ecef_to_lla(f.at(t).p_eb_e);
    const double lon_rad = c.speed_m_per_s * t / (geo::wgs84::a_m + c.h_m);
    // The ODE rate is constant here, so RK4 is exact and only rounding remains: ecef_to_lla
    // (< 1e-13 rad) plus one rounding (<= eps/2 |lon|) per 0.05 s grid step accumulated.
    const double steps = t / 0.05;
    const double tol_rad = 1e-13 + steps * kEps / 2 * lon_rad;
    EXPECT_NEAR(lla.lat_rad, 0.0, 1e-13);
    EXPECT_NEAR(lla.lon_rad, lon_rad, tol_rad);
  }
}

TEST(LevelFlight, LevelAircraftFeelsOneGAndATurnIsCoordinated) {
  // An accelerometer in level flight reads about -g along body z; in the turn -g / cos(bank)
  // along z and ~0 sideways. What remains is the Coriolis acceleration (<= 2 omega_ie V), the
  // transport-rate term (<= V^2 (1 + |tan lat|) / R), the change of gravity over the track
  // and its tilt from the ellipsoid normal (< 1e-4 m/s^2 at these distances).
  for (const LevelFlightConfig& c : {straight_config(), turn_config()}) {
    const LevelFlight f(c);
    const double V = c.speed_m_per_s;
    const double bound = 2 * geo::wgs84::omega_ie_rad_per_s * V +
                         V * V * (1 + std::abs(std::tan(c.lat_rad)) + 0.01) / 6.3e6 + 1e-4;
    for (double t = 0.0; t <= 120.0; t += 10.0) {
      const BodyTruth b = f.at(t);
      const double g = geo::gravity_e(b.p_eb_e).norm();
      EXPECT_LT(std::abs(b.f_ib_b.x()), bound) << "t = " << t;
      EXPECT_LT(std::abs(b.f_ib_b.y()), bound) << "t = " << t;
      EXPECT_LT(std::abs(b.f_ib_b.z() + g / std::cos(c.bank_rad)), bound / std::cos(c.bank_rad))
          << "t = " << t;
    }
  }
}

TEST(LevelFlight, RejectsBadConfigAndTimesOutsideItsSpan) {
  LevelFlightConfig c = straight_config();
  c.speed_m_per_s = 0.0;
  EXPECT_THROW(LevelFlight{c}, std::invalid_argument);
  c = straight_config();
  c.bank_rad = 85.0 * kDegToRad;
  EXPECT_THROW(LevelFlight{c}, std::invalid_argument);
  c = straight_config();
  c.lat_rad = 89.5 * kDegToRad;
  EXPECT_THROW(LevelFlight{c}, std::invalid_argument);
  const LevelFlight f(straight_config());
  EXPECT_NO_THROW(f.at(f.t_begin_s()));
  EXPECT_NO_THROW(f.at(f.t_end_s()));
  EXPECT_THROW(f.at(f.t_end_s() + 0.01), std::out_of_range);
  EXPECT_THROW(f.at(f.t_begin_s() - 0.01), std::out_of_range);
}

}  // namespace
}  // namespace prenav::dynamics
