// Strapdown mechanization (2.32)-(2.36): exact stationary solution, the Schuler oscillation of
// an accelerometer bias, and a manoeuvre with coning reproduced from ideal increments.
#include <prenav/geo/earth.hpp>
#include <prenav/geo/rotation.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/geo/wgs84.hpp>
#include <prenav/ins/strapdown.hpp>

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <stdexcept>
#include <vector>

using prenav::geo::kDegToRad;
using prenav::geo::kPi;

// Count heap allocations in this test binary, to check that step() makes none.
namespace {
std::atomic<long> g_allocations{0};
}
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace prenav::ins {
namespace {

using geo::Mat3;
using geo::Vec3;

double attitude_error_rad(const Mat3& C_true, const Mat3& C) {
  return geo::log_so3(C_true.transpose() * C).norm();
}

// Exact increments of a body fixed to the rotating Earth: omega_ib_b = C_e_b omega_ie_e and
// f_ib_b = -C_e_b g_e, both constant, so the increments are the rates times dt.
ImuSample stationary_sample(const NavState& s, double t_s, double dt_s) {
  const Mat3 C_e_b = s.C_b_e.transpose();
  return ImuSample::from_rates(t_s, dt_s, C_e_b * geo::omega_ie_e(),
                               -(C_e_b * geo::gravity_e(s.p_eb_e)));
}

TEST(InsStrapdown, StationaryOnRotatingEarthStaysPutFor600s) {
  // With exact increments every term cancels analytically except the O((omega_ie dt)^2)
  // remainder of resolving the specific force with the Earth-rotation mid-interval attitude,
  // (1/8)(omega_ie dt)^2 g ~ 7e-13 m/s^2, i.e. ~1e-7 m after 600 s even with the vertical
  // channel's growth (cosh(600 s / 570 s) ~ 1.6); plus rounding. 1 mm / 1e-8 rad therefore
  // catches any first-order slip (a missing rotation correction alone gives ~60 m).
  const double dt_s = 0.01;
  const int steps = 60000;
  // (latitude deg, roll rad, yaw rad)
  for (const Vec3& lla_rpy :
       {Vec3(45.0, 0.1, 1.0), Vec3(-30.0, -0.3, -2.5), Vec3(80.0, 0.0, 0.2)}) {
    NavState truth;
    const double lat = lla_rpy.x() * kDegToRad;
    const double lon = 20.0 * kDegToRad;
    truth.p_eb_e = geo::lla_to_ecef({lat, lon, 1500.0});
    truth.C_b_e = geo::C_n_e(lat, lon) * geo::euler_to_dcm(Vec3(lla_rpy.y(), -0.2, lla_rpy.z()));
    Strapdown ins(truth);
    for (int k = 1; k <= steps; ++k) ins.step(stationary_sample(truth, k * dt_s, dt_s));
    SCOPED_TRACE(testing::Message() << "lat " << lla_rpy.x() << " deg");
    EXPECT_DOUBLE_EQ(ins.state().t_s, steps * dt_s);
    EXPECT_LT((ins.state().p_eb_e - truth.p_eb_e).norm(), 1e-3);
    EXPECT_LT(ins.state().v_eb_e.norm(), 1e-5);
    EXPECT_LT(attitude_error_rad(truth.C_b_e, ins.state().C_b_e), 1e-8);
  }
}

TEST(InsStrapdown, NorthAccelerometerBiasShowsSchulerPeriod) {
  // Stationary at the equator with a 1e-4 m/s^2 north accelerometer bias. The perfect gyros
  // keep the attitude exact; the position error tilts the gravity vector by dp/R, a restoring
  // acceleration -g dp/R: dp_N'' = -(g/R) dp_N + b, so dp_N = (b R/g)(1 - cos(w_s t)) with
  // T_s = 2 pi sqrt(R/g) = 84.4 min. At the equator north is parallel to the Earth rate, so
  // Coriolis does not couple east (no Foucault beat). The vertical channel diverges with time
  // constant sqrt(R/2g) ~ 570 s (e^27 over the run), so the harness holds height and vertical
  // velocity at truth after each step, as a perfect altimeter would: the test is about the
  // horizontal loop. Tolerance 1 %: R/g here uses the geocentric radius and gravity magnitude,
  // while the loop gain is the horizontal gravity gradient, which differs by the J2 and
  // centrifugal terms (~0.3-0.5 % in w_s^2, half that in T); the zero crossings are timed by
  // linear interpolation at 10 Hz, far below 1 % of 5000 s.
  const double dt_s = 0.1;
  const double bias_m_per_s2 = 1e-4;
  const geo::Lla lla{0.0, 0.0, 0.0};
  NavState truth;
  truth.p_eb_e = geo::lla_to_ecef(lla);
  truth.C_b_e = geo::C_n_e(lla.lat_rad, lla.lon_rad);  // body = NED
  const Vec3 north_e = truth.C_b_e.col(0);
  const Vec3 up_e = -truth.C_b_e.col(2);
  const double r_m = truth.p_eb_e.norm();
  const double g_m_per_s2 = geo::gravity_e(truth.p_eb_e).norm();
  const double period_ref_s = 2.0 * kPi * std::sqrt(r_m / g_m_per_s2);
  ASSERT_NEAR(period_ref_s / 60.0, 84.4, 0.5);  // the textbook figure, as a sanity check

  ImuSample sample = stationary_sample(truth, 0.0, dt_s);
  sample.dv_ib_b.x() += bias_m_per_s2 * dt_s;
  Strapdown ins(truth);
  std::vector<double> crossings_s;
  double v_prev = 0.0;
  double max_dp_north_m = 0.0;
  const int steps = static_cast<int>(3.1 * period_ref_s / dt_s);
  for (int k = 1; k <= steps; ++k) {
    sample.t_s = k * dt_s;
    NavState s = ins.step(sample);
    geo::Lla now = geo::ecef_to_lla(s.p_eb_e);
    now.h_m = lla.h_m;
    s.p_eb_e = geo::lla_to_ecef(now);
    s.v_eb_e -= s.v_eb_e.dot(up_e) * up_e;
    ins.set_state(s);

    const double v_north = s.v_eb_e.dot(north_e);
    max_dp_north_m = std::max(max_dp_north_m, (s.p_eb_e - truth.p_eb_e).dot(north_e));
    if (k > 1 && (v_prev > 0.0) != (v_north > 0.0)) {
      crossings_s.push_back(s.t_s - dt_s * v_north / (v_north - v_prev));
    }
    v_prev = v_north;
  }
  // dv_N = (b/w_s) sin(w_s t): zero crossings at k T/2, k = 1..6 within 3.1 periods.
  ASSERT_EQ(crossings_s.size(), 6u);
  // Least-squares slope of crossing time against k (intercept free) is T/2.
  double sk = 0, st = 0, skk = 0, skt = 0;
  for (std::size_t i = 0; i < crossings_s.size(); ++i) {
    const double k = static_cast<double>(i + 1);
    sk += k;
    st += crossings_s[i];
    skk += k * k;
    skt += k * crossings_s[i];
  }
  const double n = static_cast<double>(crossings_s.size());
  const double period_s = 2.0 * (n * skt - sk * st) / (n * skk - sk * sk);
  RecordProperty("schuler_period_min", std::to_string(period_s / 60.0));
  EXPECT_NEAR(period_s / period_ref_s, 1.0, 0.01) << "period " << period_s / 60.0 << " min";
  EXPECT_NEAR(period_s / 60.0, 84.4, 0.01 * 84.4);
  // Peak north error 2 b R/g (~130 m), same 1 % reasoning.
  const double amplitude_ref_m = 2.0 * bias_m_per_s2 * r_m / g_m_per_s2;
  EXPECT_NEAR(max_dp_north_m / amplitude_ref_m, 1.0, 0.01) << "peak " << max_dp_north_m << " m";
}

// A smooth manoeuvre with coning, known in closed form, for a self-contained accuracy check:
// 200 m/s north in a fixed tangent frame, a +-50 m east weave of period 10 s (2 g), a 10 m
// vertical bob of period 15 s; attitude = initial * slow body rotation exp(omega0 t) *
// coning M(t) = Rz(w_c t) Rx(beta) Rz(-w_c t) (half-angle 0.02 rad at 1 Hz).
struct Manoeuvre {
  Vec3 p0_e;
  Mat3 C_n_e0;
  Mat3 C_b_e0;
  Vec3 omega0_b{0.02, -0.01, 0.05};
  double w_e = 2.0 * kPi / 10.0;
  double w_d = 2.0 * kPi / 15.0;
  double w_c = 2.0 * kPi;
  double beta = 0.02;

  Manoeuvre() {
    const double lat = 40.0 * kDegToRad;
    const double lon = -80.0 * kDegToRad;
    p0_e = geo::lla_to_ecef({lat, lon, 3000.0});
    C_n_e0 = geo::C_n_e(lat, lon);
    C_b_e0 = C_n_e0 * geo::euler_to_dcm(Vec3(0.05, 0.1, 0.3));
  }
  Mat3 coning(double t) const {
    return geo::exp_so3(Vec3(0, 0, w_c * t)) * geo::exp_so3(Vec3(beta, 0, 0)) *
           geo::exp_so3(Vec3(0, 0, -w_c * t));
  }
  Mat3 C_b_e(double t) const { return C_b_e0 * geo::exp_so3(omega0_b * t) * coning(t); }
  Vec3 p(double t) const {
    return p0_e +
           C_n_e0 * Vec3(200.0 * t, 50.0 * std::sin(w_e * t), 10.0 * (1.0 - std::cos(w_d * t)));
  }
  Vec3 v(double t) const {
    return C_n_e0 * Vec3(200.0, 50.0 * w_e * std::cos(w_e * t), 10.0 * w_d * std::sin(w_d * t));
  }
  Vec3 a(double t) const {
    return C_n_e0 *
           Vec3(0.0, -50.0 * w_e * w_e * std::sin(w_e * t), 10.0 * w_d * w_d * std::cos(w_d * t));
  }
  Vec3 omega_ib_b(double t) const {
    const Mat3 M = coning(t);
    const Vec3 z(0, 0, 1);
    const Vec3 omega_eb_b = M.transpose() * omega0_b + w_c * (M.transpose() * z - z);
    return omega_eb_b + C_b_e(t).transpose() * geo::omega_ie_e();
  }
  Vec3 f_ib_b(double t) const {  // (2.35) solved for f
    return C_b_e(t).transpose() *
           (a(t) - geo::gravity_e(p(t)) + 2.0 * geo::omega_ie_e().cross(v(t)));
  }
  NavState state(double t) const { return NavState{t, C_b_e(t), v(t), p(t)}; }
  // Increments by 5-point Gauss-Legendre quadrature: error ~ (w dt)^10, nil at 100 Hz.
  ImuSample sample(double t_s, double dt_s) const {
    static constexpr std::array<double, 5> x{0.0, -0.5384693101056831, 0.5384693101056831,
                                             -0.9061798459386640, 0.9061798459386640};
    static constexpr std::array<double, 5> w{0.5688888888888889, 0.4786286704993665,
                                             0.4786286704993665, 0.2369268850561891,
                                             0.2369268850561891};
    ImuSample s;
    s.t_s = t_s;
    s.dt_s = dt_s;
    for (std::size_t i = 0; i < x.size(); ++i) {
      const double t = t_s - 0.5 * dt_s * (1.0 - x[i]);
      s.dtheta_ib_b += 0.5 * dt_s * w[i] * omega_ib_b(t);
      s.dv_ib_b += 0.5 * dt_s * w[i] * f_ib_b(t);
    }
    return s;
  }
};

TEST(InsStrapdown, IdealIncrementsOfManoeuvreWithConingReproduceTruthAfter60s) {
  // The accuracy target the EKF relies on: 1 cm and 1e-5 rad after 60 s at 100 Hz.
  const Manoeuvre truth;
  const double dt_s = 0.01;
  const int steps = 6000;
  Strapdown ins(truth.state(0.0));
  double worst_p_m = 0.0;
  double worst_att_rad = 0.0;
  for (int k = 1; k <= steps; ++k) {
    const double t = k * dt_s;
    ins.step(truth.sample(t, dt_s));
    worst_p_m = std::max(worst_p_m, (ins.state().p_eb_e - truth.p(t)).norm());
    worst_att_rad = std::max(worst_att_rad, attitude_error_rad(truth.C_b_e(t), ins.state().C_b_e));
  }
  const double t_end = steps * dt_s;
  RecordProperty("worst_position_error_m", std::to_string(worst_p_m));
  RecordProperty("worst_attitude_error_rad", std::to_string(worst_att_rad));
  EXPECT_LT(worst_p_m, 0.01);
  EXPECT_LT(worst_att_rad, 1e-5);
  EXPECT_LT((ins.state().v_eb_e - truth.v(t_end)).norm(), 1e-3);  // 1 cm over the last ~10 s
}

TEST(InsStrapdown, ConingCorrectionIsWhatKeepsTheAttitudeExact) {
  // The same coning manoeuvre with the history dropped (every sample flagged as following a
  // gap) loses the two-sample coning correction. The classical coning drift of a first-order
  // rotation-vector update is ~ w_c beta^2 (w_c dt)^2 / 12 ~ 8e-7 rad/s here, i.e. ~5e-5 rad
  // in 60 s: the corrected run above must beat it by far, so the correction is both present
  // and of the right sign.
  const Manoeuvre truth;
  const double dt_s = 0.01;
  Strapdown with(truth.state(0.0));
  Strapdown without(truth.state(0.0));
  for (int k = 1; k <= 6000; ++k) {
    const ImuSample s = truth.sample(k * dt_s, dt_s);
    with.step(s);
    without.reset(without.state());  // forget the previous increment
    without.step(s);
  }
  const Mat3 C_true = truth.C_b_e(60.0);
  const double err_with = attitude_error_rad(C_true, with.state().C_b_e);
  const double err_without = attitude_error_rad(C_true, without.state().C_b_e);
  EXPECT_GT(err_without, 2e-5);
  EXPECT_LT(err_with, 0.1 * err_without);
}

TEST(InsStrapdown, StepMakesNoHeapAllocation) {
  const Manoeuvre truth;
  std::vector<ImuSample> samples;
  for (int k = 1; k <= 100; ++k) samples.push_back(truth.sample(0.01 * k, 0.01));
  Strapdown ins(truth.state(0.0));
  const long before = g_allocations.load();
  for (const ImuSample& s : samples) ins.step(s);
  const long after = g_allocations.load();
  EXPECT_EQ(after - before, 0);
  // The counter does see allocations (the test can fail).
  auto* probe = new std::vector<double>(10);
  EXPECT_GE(g_allocations.load() - after, 2);
  delete probe;
}

TEST(InsStrapdown, FreeFunctionMatchesClassAndResetForgetsHistory) {
  const Manoeuvre truth;
  NavState s = truth.state(0.0);
  StrapdownHistory h;
  Strapdown ins(s);
  for (int k = 1; k <= 10; ++k) {
    const ImuSample imu = truth.sample(0.01 * k, 0.01);
    strapdown_step(s, h, imu);
    ins.step(imu);
  }
  EXPECT_TRUE(ins.history().valid);
  EXPECT_EQ(s.p_eb_e, ins.state().p_eb_e);  // bit-identical: same code path
  EXPECT_EQ(s.C_b_e, ins.state().C_b_e);
  ins.reset(truth.state(0.0));
  EXPECT_FALSE(ins.history().valid);
  EXPECT_THROW(ins.step(ImuSample{0.01, 0.0, Vec3::Zero(), Vec3::Zero()}), std::invalid_argument);
  EXPECT_EQ(ins.state().p_eb_e, truth.p0_e);
}

}  // namespace
}  // namespace prenav::ins
