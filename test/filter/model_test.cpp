// Process model: Van Loan against closed forms, F against finite differences of the
// nonlinear propagation, and the lead model against the straight-and-level truth.
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/filter/ekf.hpp>
#include <prenav/filter/model.hpp>
#include <prenav/geo/earth.hpp>
#include <prenav/geo/units.hpp>

#include <gtest/gtest.h>
#include <unsupported/Eigen/MatrixFunctions>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

using prenav::geo::kDegToRad;

namespace prenav::filter {
namespace {

TEST(FilterModel, VanLoanMatchesClosedForms) {
  // Two decoupled systems inside the 24-state structure:
  //  - a double integrator (states 0, 3) driven by white acceleration of PSD q:
  //    Phi = [1 dt; 0 1], Qd = q [dt^3/3, dt^2/2; dt^2/2, dt];
  //  - a first-order Gauss-Markov (state 9) of PSD q2: Phi = e^{-dt/tau},
  //    Qd = q2 tau / 2 (1 - e^{-2 dt/tau}).
  Mat24 F = Mat24::Zero();
  Mat24x18 G = Mat24x18::Zero();
  Vec18 q = Vec18::Zero();
  const double tau = 7.0;
  F(0, 3) = 1.0;
  G(3, 0) = 1.0;
  q[0] = 0.3;
  F(9, 9) = -1.0 / tau;
  G(9, 6) = 1.0;
  q[6] = 0.02;
  const double dt = 0.8;
  Mat24 Phi;
  Mat24 Qd;
  van_loan(F, G, q, dt, Phi, Qd);
  // The Pade approximant is accurate to ~1e-15 relative; allow a few ulps of 1.
  EXPECT_NEAR(Phi(0, 3), dt, 1e-14);
  EXPECT_NEAR(Phi(0, 0), 1.0, 1e-14);
  EXPECT_NEAR(Phi(9, 9), std::exp(-dt / tau), 1e-14);
  EXPECT_NEAR(Qd(0, 0), q[0] * dt * dt * dt / 3.0, 1e-14);
  EXPECT_NEAR(Qd(0, 3), q[0] * dt * dt / 2.0, 1e-14);
  EXPECT_NEAR(Qd(3, 3), q[0] * dt, 1e-14);
  EXPECT_NEAR(Qd(9, 9), q[6] * tau / 2.0 * (1.0 - std::exp(-2.0 * dt / tau)), 1e-14);
  EXPECT_NEAR(Qd(0, 9), 0.0, 1e-16);
  EXPECT_LT((Phi - (F * dt).exp()).norm(), 1e-13);  // Phi = expm(F dt)
}

// The straight-and-level formation: lead on a rhumb line at 45 deg, wing at pre-contact.
struct Scenario {
  std::shared_ptr<dynamics::LevelFlight> lead;
  std::shared_ptr<dynamics::Formation> wing;
};

Scenario straight_level(double heading_deg) {
  dynamics::LevelFlightConfig lc;
  lc.heading_rad = heading_deg * kDegToRad;
  lc.duration_s = 120.0;
  Scenario s;
  s.lead = std::make_shared<dynamics::LevelFlight>(lc);
  s.wing = std::make_shared<dynamics::Formation>(
      s.lead, dynamics::FormationGeometry{},
      dynamics::FormationSchedule::hold(dynamics::FormationPosition::kPrecontact));
  return s;
}

FilterConfig test_config() {
  FilterConfig c;
  c.imu = ins::ImuErrorModel::ideal(0.01);
  c.imu.accel_bias_time_constant_s = 3600.0;
  c.imu.gyro_bias_time_constant_s = 3600.0;
  return c;
}

TEST(FilterModel, LeadModelReproducesStraightAndLevelTruth) {
  // Straight and level on a rhumb line is the model's noise-free realisation (v_x at its
  // reference, zero roll and pitch, constant heading). The midpoint rule's local error is
  // ~(V dt)^3 / R^2 ~ 1e-13 m per step, so 60 s at 100 Hz must stay within a millimetre
  // (the bound is set by the truth's own lat/lon integration, also far below it).
  for (double heading : {0.0, 45.0, 90.0}) {
    const Scenario s = straight_level(heading);
    LeadState lead = lead_state_from(s.lead->at(0.0).nav_state());
    const FilterConfig c = test_config();
    for (int k = 0; k < 6000; ++k) propagate_lead(lead, c.lead, lead.v_L_L.x(), 0.01);
    const dynamics::BodyTruth truth = s.lead->at(60.0);
    EXPECT_LT((lead.p_L_e - truth.p_eb_e).norm(), 1e-3) << heading;
    EXPECT_LT((lead.C_L_e() - truth.C_b_e).norm(), 1e-9) << heading;
  }
}

TEST(FilterModel, ErrorDynamicsMatchFiniteDifferencesOfThePropagation) {
  // Phi = expm(F dt) from error_dynamics() against central differences of the nonlinear
  // propagation the filter runs (bias-compensated mechanization, bias decay, lead model):
  // column j of Phi is [x(t1; x0 (+) h e_j) [-] x(t1; x0) - same for -h] / 2h. The lead is
  // given roll, pitch and side/vertical velocity so every block of (3.15)-(3.17) and the lead
  // position rows (with the attitude term the printed (3.16) omits) are exercised.
  // Tolerance: F is frozen at t0 over dt = 0.1 s; the nominal's fastest change is the lead's
  // velocity direction (roll decay phi/tau plus turn rate g tan(phi)/V ~ 5e-3 /s), which
  // makes the frozen-F error ~ 1/2 (5e-3 /s) dt ~ 2.5e-4 of a column of Phi - I. Allow 1e-3.
  const Scenario s = straight_level(45.0);
  const double t0 = 10.0;
  const double dt_imu = 0.01;
  NominalState x0 = nominal_from(s.wing->at(t0).nav_state(), s.lead->at(t0).nav_state());
  x0.lead.rpy_rad.x() = 2.0 * kDegToRad;
  x0.lead.rpy_rad.y() = 1.0 * kDegToRad;
  x0.lead.v_L_L += Vec3(0.3, 0.4, -0.3);
  x0.accel_bias_b = Vec3(1e-3, -2e-3, 3e-3);
  x0.gyro_bias_b = Vec3(1e-6, 2e-6, -1e-6);
  FilterConfig c = test_config();
  c.lead.vx_ref_m_per_s = x0.lead.v_L_L.x() - 0.5;  // a v_x deviation to decay
  c.imu.accel_bias_time_constant_s = 50.0;          // make the bias decay visible
  c.imu.gyro_bias_time_constant_s = 30.0;
  std::vector<ins::ImuSample> imu;
  for (int k = 1; k <= 10; ++k)
    imu.push_back(dynamics::ideal_imu(*s.wing, t0 + k * dt_imu, dt_imu));

  auto propagate = [&](const NominalState& start) {
    // A filter with no covariance step in the window (rate far below 1/dt).
    FilterConfig cc = c;
    cc.filter_rate_hz = 1e-3;
    RelativeNavFilter f(cc, start, Mat24::Identity());
    for (const ins::ImuSample& m : imu) f.propagate(m);
    return f.nominal();
  };
  const NominalState x1 = propagate(x0);

  Vec3 f_ib_n = Vec3::Zero();
  {
    const geo::Lla lla = geo::ecef_to_lla(x0.wing.p_eb_e);
    const Mat3 C_b_n = geo::C_e_n(lla.lat_rad, lla.lon_rad) * x0.wing.C_b_e;
    for (const ins::ImuSample& m : imu) f_ib_n += C_b_n * (m.dv_ib_b - x0.accel_bias_b * dt_imu);
    f_ib_n /= 0.1;
  }
  Mat24 F;
  Mat24x18 G;
  error_dynamics(x0, f_ib_n, c, F, G);
  const Mat24 Phi = (F * 0.1).exp();

  Vec24 h;
  h << Vec3::Constant(1.0), Vec3::Constant(0.1), Vec3::Constant(1e-3), Vec3::Constant(1e-2),
      Vec3::Constant(1e-3), Vec3::Constant(1.0), Vec3::Constant(0.1), Vec3::Constant(1e-3);
  double worst = 0.0;
  for (int j = 0; j < kStateDim; ++j) {
    Vec24 d = Vec24::Zero();
    d[j] = h[j];
    const Vec24 plus = boxminus(propagate(boxplus(x0, d)), x1);
    const Vec24 minus = boxminus(propagate(boxplus(x0, -d)), x1);
    const Vec24 col = (plus - minus) / (2.0 * h[j]);
    Vec24 dyn = Phi.col(j);
    dyn[j] -= 1.0;
    const double err = (col - Phi.col(j)).norm();
    const double rel = err / std::max(dyn.norm(), 1e-9);
    worst = std::max(worst, rel);
    EXPECT_LT(rel, 1e-3) << "column " << j << " |Phi_j - e_j| = " << dyn.norm() << " err = " << err;
  }
  RecordProperty("worst_relative_error", std::to_string(worst));
}

}  // namespace
}  // namespace prenav::filter

namespace prenav::filter {
namespace {

// A lead flying north at 200 m/s, level, at the wing's position (so that nL and the wing's n
// coincide), with the attitude covariance given.
NominalState lead_north_at_200(const Vec3& p_e) {
  NominalState x;
  x.wing.p_eb_e = p_e;
  x.lead.p_L_e = p_e;
  x.lead.v_L_L = Vec3(200.0, 0.0, 0.0);
  return x;
}

// lead_velocity_second_order_moment by hand: a heading error psi ~ N(0, s^2) rotates u = U x
// by [phi x]^2 u = -psi^2 u, so a = -psi^2 U / 2 along the flight path and E[a a^T]_xx =
// U^2 E[psi^4] / 4 = 3 U^2 s^4 / 4 (Gaussian fourth moment); a roll error turns u about
// itself (no second-order term). The quadrature is exact for quartics: 1e-12 relative.
TEST(FilterModel, SecondOrderLeadVelocityMomentByHand) {
  const Vec3 p_e = geo::lla_to_ecef({39.78 * kDegToRad, -84.05 * kDegToRad, 7620.0});
  const NominalState x = lead_north_at_200(p_e);
  const double s = 5.0 * kDegToRad;
  Mat3 P_yaw = Mat3::Zero();
  P_yaw(2, 2) = s * s;
  const Mat3 m = lead_velocity_second_order_moment(x, P_yaw);
  const double expected = 0.75 * 200.0 * 200.0 * std::pow(s, 4);  // 1.74 m^2/s^2
  EXPECT_NEAR(m(0, 0), expected, 1e-12 * expected);
  EXPECT_NEAR(m.cwiseAbs().sum() - std::abs(m(0, 0)), 0.0, 1e-12 * expected);
  Mat3 P_roll = Mat3::Zero();
  P_roll(0, 0) = s * s;
  EXPECT_NEAR(lead_velocity_second_order_moment(x, P_roll).norm(), 0.0, 1e-12 * expected);
}

// Against Monte Carlo for a general attitude covariance (correlated roll, pitch and heading
// of degrees, a pitched and banked lead): 200,000 draws of a a^T. The estimator of a fourth
// moment of a Gaussian has a relative standard deviation of about sqrt(96 / 9) / sqrt(N) =
// 0.73% per entry on the diagonal; 4% is over five of them (fixed seed).
TEST(FilterModel, SecondOrderLeadVelocityMomentMatchesMonteCarlo) {
  const Vec3 p_e = geo::lla_to_ecef({39.78 * kDegToRad, -84.05 * kDegToRad, 7620.0});
  NominalState x = lead_north_at_200(p_e);
  x.lead.rpy_rad = Vec3(3.0, 2.0, 40.0) * kDegToRad;
  x.lead.v_L_L = Vec3(195.0, 2.0, 8.0);
  Mat3 L;
  L << 1.0, 0.0, 0.0, 0.3, 1.5, 0.0, -0.4, 0.2, 4.0;
  const Mat3 P = (L * kDegToRad) * (L * kDegToRad).transpose();
  const Mat3 m = lead_velocity_second_order_moment(x, P);

  const Mat3 E = detail::euler_rate_matrix(x.lead.rpy_rad);
  const Vec3 u = x.lead.C_L_nL() * x.lead.v_L_L;
  std::mt19937_64 rng(20);
  std::normal_distribution<double> n(0.0, 1.0);
  Mat3 mc = Mat3::Zero();
  const int N = 200000;
  for (int i = 0; i < N; ++i) {
    const Vec3 eps = (L * kDegToRad) * Vec3(n(rng), n(rng), n(rng));
    const Vec3 phi = E * eps;
    const Vec3 a = 0.5 * (phi * phi.dot(u) - phi.squaredNorm() * u);
    mc += a * a.transpose() / N;
  }
  // The lead at the wing: no rotation between their NED frames.
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(m(i, i), mc(i, i), 0.04 * mc(i, i)) << i;
  }
  EXPECT_NEAR(m(0, 1), mc(0, 1), 0.04 * std::sqrt(mc(0, 0) * mc(1, 1)));
  EXPECT_NEAR(m(0, 2), mc(0, 2), 0.04 * std::sqrt(mc(0, 0) * mc(2, 2)));
  EXPECT_NEAR(m(1, 2), mc(1, 2), 0.04 * std::sqrt(mc(1, 1) * mc(2, 2)));
}

}  // namespace
}  // namespace prenav::filter
