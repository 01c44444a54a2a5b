// Truth motion of issue 12: the spectral processes have the statistics they are drawn for and
// exact derivatives and integrals; the perturbed tanker and the wandering receiver keep exact
// IMU truth (an ideal IMU mechanized reproduces them, as the unperturbed trajectories do in
// mechanization_test.cpp, to the same 1 cm / 1e-5 rad after 60 s); the tanker's motion has the
// lead model's statistics (3.9)-(3.14).
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/dynamics/perturbed_flight.hpp>
#include <prenav/dynamics/spectral_process.hpp>
#include <prenav/dynamics/truth.hpp>
#include <prenav/filter/state.hpp>
#include <prenav/geo/rotation.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/ins/strapdown.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

using prenav::geo::kDegToRad;

namespace prenav::dynamics {
namespace {

TEST(SpectralProcess, DerivativesAndIntegralsAreExact) {
  std::mt19937_64 rng(5);
  const SpectralProcess p = SpectralProcess::gauss_markov(0.7, 3.0, 5.0, 16, rng, 2.0);
  const double h = 1e-4;
  for (double t : {2.0, 3.3, 17.9}) {
    const Eigen::Vector3d x = p.value(t);
    // Central differences: truncation h^2 x''' / 6 ~ 1e-8 x (w_max = 5 rad/s).
    EXPECT_NEAR(x(1), (p.value(t + h)(0) - p.value(t - h)(0)) / (2 * h), 1e-6);
    EXPECT_NEAR(x(2), (p.value(t + h)(1) - p.value(t - h)(1)) / (2 * h), 1e-5);
    const Eigen::Vector4d i = p.with_integral(t);
    const Eigen::Vector4d ii = p.with_double_integral(t);
    EXPECT_NEAR(i(1), x(0), 1e-12);
    EXPECT_NEAR(ii(1), i(0), 1e-12);
    EXPECT_NEAR(x(0), (p.with_integral(t + h)(0) - p.with_integral(t - h)(0)) / (2 * h), 1e-7);
    EXPECT_NEAR(i(0),
                (p.with_double_integral(t + h)(0) - p.with_double_integral(t - h)(0)) / (2 * h),
                1e-7);
  }
  // Both integrals start at 0 at t0.
  EXPECT_EQ(p.with_integral(2.0)(0), 0.0);
  EXPECT_NEAR(p.with_double_integral(2.0)(0), 0.0, 1e-15);
}

TEST(SpectralProcess, GaussMarkovAndRandomWalkHaveTheirStatistics) {
  // 2000 draws: the sample variance of N(0, s^2) is within s^2 (1 +/- 3 sqrt(2 / N)) = 9.5%
  // (3 sigma); the band (1 / (20 tau) .. 20 / tau) holds 97% of a Gauss-Markov's variance.
  std::mt19937_64 rng(11);
  const int N = 2000;
  double v_gm = 0.0, v_rw = 0.0;
  for (int i = 0; i < N; ++i) {
    const SpectralProcess gm = SpectralProcess::gauss_markov(2.0, 5.0, 4.0, 24, rng);
    v_gm += std::pow(gm.value(123.0)(0), 2);
    // A random walk of intensity q: Var[x(T) - x(0)] = q T for T well inside 1 / w_min.
    const SpectralProcess rw = SpectralProcess::random_walk(0.01, 0.1 / 600.0, 4.0, 24, rng);
    v_rw += std::pow(rw.value(60.0)(0) - rw.value(0.0)(0), 2);
  }
  EXPECT_NEAR(v_gm / N, 4.0 * 0.97, 4.0 * 0.1);
  EXPECT_NEAR(v_rw / N, 0.01 * 60.0, 0.6 * 0.12);
}

LevelFlightConfig base(double bank_deg) {
  LevelFlightConfig c;
  c.lat_rad = 39.78 * kDegToRad;
  c.lon_rad = -84.05 * kDegToRad;
  c.h_m = 7620.0;
  c.heading_rad = 30.0 * kDegToRad;
  c.speed_m_per_s = 200.0;
  c.bank_rad = bank_deg * kDegToRad;
  c.duration_s = 70.0;
  return c;
}

// Kinematic consistency by finite differences: v = p', a = v', C' = C [omega x], omega'.
// Richardson-extrapolated central differences (error ~ h^4 f^(5) / 30, 1e-8 for the 20 rad/s
// turbulence at h = 1 ms) against rounding of ECEF positions (6.4e6 m x 1e-16 / h ~ 1e-6 m/s).
template <typename F>
auto derivative(F&& f, double t, double h) {
  const auto d = [&](double s) { return ((f(t + s) - f(t - s)) / (2 * s)).eval(); };
  return ((4.0 * d(h / 2) - d(h)) / 3.0).eval();
}

void expect_consistent(const RigidTrajectory& tr, double t) {
  const double h = 2e-3;
  const RigidMotion m = tr.motion(t);
  const auto p = [&](double s) { return tr.motion(s).truth.p_eb_e; };
  const auto v = [&](double s) { return tr.motion(s).truth.v_eb_e; };
  const auto w = [&](double s) { return tr.motion(s).omega_eb_b; };
  const auto rot = [&](double s) {  // the rotation from t to s, in the body frame at t
    return geo::log_so3(m.truth.C_b_e.transpose() * tr.motion(s).truth.C_b_e);
  };
  EXPECT_LT((m.truth.v_eb_e - derivative(p, t, h)).norm(), 1e-5);
  EXPECT_LT((m.truth.a_eb_e - derivative(v, t, h)).norm(), 1e-5);
  EXPECT_LT((m.omega_eb_b - derivative(rot, t, h)).norm(), 1e-9);
  EXPECT_LT((m.omega_dot_eb_b - derivative(w, t, h)).norm(), 1e-7);
}

double mechanization_error_m(const Trajectory& truth) {
  const double dt = 0.01;
  ins::Strapdown ins(truth.at(0.0).nav_state());
  for (int k = 1; k <= 6000; ++k) ins.step(ideal_imu(truth, k * dt, dt));
  const BodyTruth end = truth.at(60.0);
  EXPECT_LT(geo::log_so3(ins.state().C_b_e * end.C_b_e.transpose()).norm(), 1e-5);
  return (ins.state().p_eb_e - end.p_eb_e).norm();
}

TEST(PerturbedFlight, KinematicsAreConsistentAndTheIdealImuReproducesThem) {
  for (double bank : {0.0, 30.0}) {
    std::mt19937_64 rng(7);
    auto lead = std::make_shared<PerturbedFlight>(std::make_shared<LevelFlight>(base(bank)),
                                                  LeadMotionConfig{}, rng);
    WanderConfig wc;
    wc.position_sigma_m = Eigen::Vector3d(0.5, 0.3, 0.3);
    wc.attitude_sigma_rad = Eigen::Vector3d(0.5, 0.5, 0.5) * kDegToRad;
    wc.turbulence_position_sigma_m = 0.05;
    wc.turbulence_attitude_sigma_rad = 0.1 * kDegToRad;
    const Formation wing(lead, FormationGeometry{},
                         FormationSchedule::hold(FormationPosition::kPrecontact),
                         std::make_shared<Wander>(wc, rng, 0.0));
    for (double t : {0.5, 21.3, 44.4}) {
      expect_consistent(*lead, t);
      expect_consistent(wing, t);
    }
    EXPECT_LT(mechanization_error_m(*lead), 0.01) << "bank " << bank;
    EXPECT_LT(mechanization_error_m(wing), 0.01) << "bank " << bank;
  }
}

TEST(PerturbedFlight, TheTankerMovesWithTheLeadModelsStatistics) {
  // 400 tankers: the lead state (filter/state.hpp) of each at 40 s against the unperturbed
  // flight. Roll and the v_x deviation are Gauss-Markov (sigma as configured, 97% of it in
  // band); v_y accumulates as a random walk from 0 (variance q t). 3-sigma bounds of a sample
  // variance of 400: +/- 21%.
  const LeadMotionConfig c;
  const auto flat = std::make_shared<LevelFlight>(base(0.0));
  const filter::LeadState ref = filter::lead_state_from(flat->at(40.0).nav_state());
  std::mt19937_64 rng(17);
  const int N = 400;
  double roll2 = 0.0, vx2 = 0.0, vy2 = 0.0;
  for (int i = 0; i < N; ++i) {
    const PerturbedFlight p(flat, c, rng);
    const filter::LeadState s = filter::lead_state_from(p.at(40.0).nav_state());
    roll2 += std::pow(s.rpy_rad.x() - ref.rpy_rad.x(), 2);
    vx2 += std::pow(s.v_L_L.x() - ref.v_L_L.x(), 2);
    vy2 += std::pow(s.v_L_L.y() - ref.v_L_L.y(), 2);
  }
  EXPECT_NEAR(roll2 / N, 0.97 * std::pow(c.sigma_roll_rad, 2),
              0.25 * std::pow(c.sigma_roll_rad, 2));
  EXPECT_NEAR(vx2 / N, 0.97 * std::pow(c.sigma_vx_m_per_s, 2),
              0.25 * std::pow(c.sigma_vx_m_per_s, 2));
  EXPECT_NEAR(vy2 / N, c.psd_vy_m2_per_s3 * 40.0, 0.25 * c.psd_vy_m2_per_s3 * 40.0);
}

}  // namespace
}  // namespace prenav::dynamics
