// IMU simulator (3.1)-(3.4): determinism, the bias processes' sigma and time constant, the
// random-walk noise, scale factors. Fixed seeds; each tolerance is 4 standard deviations of
// the estimator for the sample size used (derived next to it), so a correct simulator fails
// with probability ~1e-4 per check and a wrong constant (factor sqrt(2), dt vs sqrt(dt),
// hours vs seconds) fails with certainty. The exactness of the Gauss-Markov discretisation
// itself (which the statistics could only resolve to ~2 %) is checked to rounding below.
#include <prenav/ins/gauss_markov.hpp>
#include <prenav/ins/imu_model.hpp>
#include <prenav/ins/imu_simulator.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <string>

// Count heap allocations in this test binary, to check that corrupt() makes none.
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

const std::string kConfigDir = std::string(PRENAV_SOURCE_DIR) + "/config";

ImuSample zero_sample(double t_s, double dt_s) {
  ImuSample s;
  s.t_s = t_s;
  s.dt_s = dt_s;
  return s;
}

TEST(InsImuSimulator, SameSeedGivesBitIdenticalOutput) {
  const ImuErrorModel m = load_imu_preset(kConfigDir + "/imu/hg1700.yaml");
  ImuSimulator a(m, 42);
  ImuSimulator b(m, 42);
  ImuSimulator c(m, 43);
  int differ = 0;
  for (int k = 1; k <= 2000; ++k) {
    ImuSample ideal = ImuSample::from_rates(0.01 * k, 0.01, {0.1, -0.2, 0.3}, {0.5, 0.0, -9.8});
    const ImuSample sa = a.corrupt(ideal);
    const ImuSample sb = b.corrupt(ideal);
    const ImuSample sc = c.corrupt(ideal);
    ASSERT_EQ(sa.dtheta_ib_b, sb.dtheta_ib_b) << "sample " << k;  // exact, not near
    ASSERT_EQ(sa.dv_ib_b, sb.dv_ib_b) << "sample " << k;
    EXPECT_EQ(sa.t_s, ideal.t_s);
    EXPECT_EQ(sa.dt_s, ideal.dt_s);
    differ += (sa.dtheta_ib_b != sc.dtheta_ib_b) ? 1 : 0;
  }
  EXPECT_EQ(a.gyro_bias_rad_per_s(), b.gyro_bias_rad_per_s());
  EXPECT_EQ(a.accel_scale_factor(), b.accel_scale_factor());
  EXPECT_EQ(differ, 2000);  // another seed is another realisation
}

TEST(InsImuSimulator, CorruptMakesNoHeapAllocation) {
  ImuSimulator sim(load_imu_preset(kConfigDir + "/imu/h764g.yaml"), 3);
  const long before = g_allocations.load();
  for (int k = 1; k <= 100; ++k) sim.corrupt(zero_sample(0.01 * k, 0.01));
  EXPECT_EQ(g_allocations.load() - before, 0);
}

TEST(InsImuSimulator, ErrorsEnterAsModelled) {
  // Without white noise the measurement is exactly (1 + s) x + bias dt per axis, with the
  // bias and scale factor the accessors report.
  ImuErrorModel m = load_imu_preset(kConfigDir + "/imu/hg1700.yaml");
  m.gyro_arw_rad_per_sqrt_s = 0.0;
  m.accel_vrw_m_per_s_per_sqrt_s = 0.0;
  ImuSimulator sim(m, 7);
  const double dt = 0.01;
  for (int k = 1; k <= 5; ++k) {
    const ImuSample ideal = ImuSample::from_rates(k * dt, dt, {0.5, -1.0, 2.0}, {3.0, -4.0, -9.8});
    const ImuSample meas = sim.corrupt(ideal);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(meas.dtheta_ib_b[i],
                  (1.0 + sim.gyro_scale_factor()[i]) * ideal.dtheta_ib_b[i] +
                      sim.gyro_bias_rad_per_s()[i] * dt,
                  1e-17);
      EXPECT_NEAR(meas.dv_ib_b[i],
                  (1.0 + sim.accel_scale_factor()[i]) * ideal.dv_ib_b[i] +
                      sim.accel_bias_m_per_s2()[i] * dt,
                  1e-15);
    }
  }
  EXPECT_GT(sim.gyro_bias_rad_per_s().norm(), 0.0);
  EXPECT_GT(sim.accel_scale_factor().norm(), 0.0);
  // The ideal model passes samples through untouched.
  ImuSimulator ideal_sim(ImuErrorModel::ideal(dt), 7);
  const ImuSample ideal = ImuSample::from_rates(dt, dt, {0.5, -1.0, 2.0}, {3.0, -4.0, -9.8});
  EXPECT_EQ(ideal_sim.corrupt(ideal).dv_ib_b, ideal.dv_ib_b);
}

// Zero-mean AR(1) statistics accumulated on the fly: the sample variance of N values has
// relative std sqrt(2/N_eff) with N_eff = N (1 - phi^2)/(1 + phi^2); the lag-1 coefficient
// estimate sum x_k x_k+1 / sum x_k^2 has std sqrt((1 - phi^2)/N).
struct Ar1Accumulator {
  double s00 = 0.0;
  double s01 = 0.0;
  double prev = 0.0;
  long count = 0;
  void add(double x) {
    if (count > 0) {
      s00 += prev * prev;
      s01 += prev * x;
    }
    prev = x;
    ++count;
  }
  double variance() const { return s00 / static_cast<double>(count - 1); }
  double phi() const { return s01 / s00; }
};

TEST(InsImuSimulator, BiasesHaveConfiguredSigmaAndTimeConstant) {
  // One long run, dt = 1 s, tau_g = 50 s and tau_a = 200 s (short enough to see many
  // correlation times), N = 1e6 samples per axis, three axes pooled.
  ImuErrorModel m = ImuErrorModel::ideal(1.0);
  m.gyro_bias_sigma_rad_per_s = 1e-4;
  m.gyro_bias_time_constant_s = 50.0;
  m.accel_bias_sigma_m_per_s2 = 0.02;
  m.accel_bias_time_constant_s = 200.0;
  const double dt = 1.0;
  const int n = 1000000;
  ImuSimulator sim(m, 2009);
  Ar1Accumulator gyro[3], accel[3];
  for (int k = 1; k <= n; ++k) {
    sim.corrupt(zero_sample(k * dt, dt));
    for (int i = 0; i < 3; ++i) {
      gyro[i].add(sim.gyro_bias_rad_per_s()[i]);
      accel[i].add(sim.accel_bias_m_per_s2()[i]);
    }
  }
  struct Case {
    const Ar1Accumulator* axes;
    double sigma;
    double tau_s;
    const char* what;
  };
  for (const Case& c :
       {Case{gyro, m.gyro_bias_sigma_rad_per_s, m.gyro_bias_time_constant_s, "gyro"},
        Case{accel, m.accel_bias_sigma_m_per_s2, m.accel_bias_time_constant_s, "accel"}}) {
    SCOPED_TRACE(c.what);
    double variance = 0.0;
    double phi = 0.0;
    for (int i = 0; i < 3; ++i) {
      variance += c.axes[i].variance() / 3.0;
      phi += c.axes[i].phi() / 3.0;
    }
    const double phi_true = std::exp(-dt / c.tau_s);
    const double n_pooled = 3.0 * n;
    const double n_eff = n_pooled * (1 - phi_true * phi_true) / (1 + phi_true * phi_true);
    // gyro: N_eff = 6e4 -> 0.58 % std, tol 2.3 %; accel: 1.5e4 -> 1.2 %, tol 4.6 %.
    EXPECT_NEAR(variance / (c.sigma * c.sigma), 1.0, 4.0 * std::sqrt(2.0 / n_eff));
    // gyro: std(phi) = 1.1e-4, tol 4.6e-4; accel: 5.8e-5, tol 2.3e-4.
    const double phi_tol = 4.0 * std::sqrt((1 - phi_true * phi_true) / n_pooled);
    EXPECT_NEAR(phi, phi_true, phi_tol);
    // The same bound as a time constant, tau = -dt/ln(phi): d tau/tau = d phi/(phi |ln phi|)
    // (gyro 2.3 %, accel 4.6 %); 5 % margin for the curvature of the log over that range.
    EXPECT_NEAR(-dt / std::log(phi) / c.tau_s, 1.0,
                1.05 * phi_tol / (phi_true * std::abs(std::log(phi_true))));
  }
}

TEST(InsImuSimulator, Hg1700BiasesStartStationaryAndDecorrelateOverTau) {
  // Across M = 2000 runs (seeds) of the real preset (tau = 1 h), 3 axes -> n = 6000 values:
  // the first-sample bias has variance sigma^2 (stationary start; rel. std sqrt(2/n) = 1.8 %,
  // tol 7.3 %), and after 100 exact steps of tau/100 its correlation with the start is
  // exp(-1) = 0.368 (std (1 - rho^2)/sqrt(n) = 0.011, tol 0.045) while the variance stays
  // sigma^2. The IMU-rate dt is irrelevant to these statistics (exact discretisation), so
  // the test steps at 36 s to stay fast.
  const ImuErrorModel m = load_imu_preset(kConfigDir + "/imu/hg1700.yaml");
  const double dt = m.gyro_bias_time_constant_s / 100.0;
  const int runs = 2000;
  double g00 = 0, g11 = 0, g01 = 0, a00 = 0, a11 = 0, a01 = 0;
  for (int r = 0; r < runs; ++r) {
    ImuSimulator sim(m, 1000 + r);
    sim.corrupt(zero_sample(dt, dt));
    const Eigen::Vector3d g0 = sim.gyro_bias_rad_per_s();
    const Eigen::Vector3d a0 = sim.accel_bias_m_per_s2();
    for (int k = 2; k <= 101; ++k) sim.corrupt(zero_sample(k * dt, dt));
    const Eigen::Vector3d& g1 = sim.gyro_bias_rad_per_s();
    const Eigen::Vector3d& a1 = sim.accel_bias_m_per_s2();
    g00 += g0.squaredNorm();
    g11 += g1.squaredNorm();
    g01 += g0.dot(g1);
    a00 += a0.squaredNorm();
    a11 += a1.squaredNorm();
    a01 += a0.dot(a1);
  }
  const double n = 3.0 * runs;
  const double var_tol = 4.0 * std::sqrt(2.0 / n);
  const double rho = std::exp(-1.0);
  const double rho_tol = 4.0 * (1 - rho * rho) / std::sqrt(n);
  const double sg2 = m.gyro_bias_sigma_rad_per_s * m.gyro_bias_sigma_rad_per_s;
  const double sa2 = m.accel_bias_sigma_m_per_s2 * m.accel_bias_sigma_m_per_s2;
  EXPECT_NEAR(g00 / n / sg2, 1.0, var_tol);
  EXPECT_NEAR(g11 / n / sg2, 1.0, var_tol);
  EXPECT_NEAR(g01 / std::sqrt(g00 * g11), rho, rho_tol);
  EXPECT_NEAR(a00 / n / sa2, 1.0, var_tol);
  EXPECT_NEAR(a11 / n / sa2, 1.0, var_tol);
  EXPECT_NEAR(a01 / std::sqrt(a00 * a11), rho, rho_tol);
}

TEST(InsImuSimulator, WhiteNoiseIsTheConfiguredRandomWalk) {
  // Biases and scale factors off: each increment is pure noise with variance ARW^2 dt
  // (VRW^2 dt). N = 1e5 samples x 3 axes: variance rel. std sqrt(2/3e5) = 0.26 %, tol 1.03 %;
  // whiteness: lag-1 correlation std 1/sqrt(3e5), tol 4/sqrt(3e5) = 0.0073; the mean of the
  // summed increments (the random walk after 1000 s) has std ARW sqrt(T / 3).
  ImuErrorModel m = load_imu_preset(kConfigDir + "/imu/hg1700.yaml");
  m.gyro_bias_sigma_rad_per_s = m.accel_bias_sigma_m_per_s2 = 0.0;
  m.gyro_scale_factor_sigma = m.accel_scale_factor_sigma = 0.0;
  const double dt = m.sample_interval_s;
  const int n = 100000;
  ImuSimulator sim(m, 1700);
  double g2 = 0, a2 = 0, g01 = 0, a01 = 0;
  Eigen::Vector3d g_sum = Eigen::Vector3d::Zero(), a_sum = Eigen::Vector3d::Zero();
  Eigen::Vector3d g_prev = Eigen::Vector3d::Zero(), a_prev = Eigen::Vector3d::Zero();
  for (int k = 1; k <= n; ++k) {
    const ImuSample s = sim.corrupt(zero_sample(k * dt, dt));
    g2 += s.dtheta_ib_b.squaredNorm();
    a2 += s.dv_ib_b.squaredNorm();
    g01 += s.dtheta_ib_b.dot(g_prev);
    a01 += s.dv_ib_b.dot(a_prev);
    g_sum += s.dtheta_ib_b;
    a_sum += s.dv_ib_b;
    g_prev = s.dtheta_ib_b;
    a_prev = s.dv_ib_b;
  }
  const double n3 = 3.0 * n;
  const double arw2 = m.gyro_arw_rad_per_sqrt_s * m.gyro_arw_rad_per_sqrt_s;
  const double vrw2 = m.accel_vrw_m_per_s_per_sqrt_s * m.accel_vrw_m_per_s_per_sqrt_s;
  EXPECT_NEAR(g2 / n3 / (arw2 * dt), 1.0, 4.0 * std::sqrt(2.0 / n3));
  EXPECT_NEAR(a2 / n3 / (vrw2 * dt), 1.0, 4.0 * std::sqrt(2.0 / n3));
  EXPECT_NEAR(g01 / g2, 0.0, 4.0 / std::sqrt(n3));
  EXPECT_NEAR(a01 / a2, 0.0, 4.0 / std::sqrt(n3));
  const double t = n * dt;
  EXPECT_NEAR(g_sum.sum() / 3.0, 0.0, 4.0 * std::sqrt(arw2 * t / 3.0));
  EXPECT_NEAR(a_sum.sum() / 3.0, 0.0, 4.0 * std::sqrt(vrw2 * t / 3.0));
}

TEST(InsImuSimulator, ScaleFactorsDrawnOncePerRunWithConfiguredSigma) {
  // 2000 runs x 3 axes: variance rel. std sqrt(2/6000) = 1.8 %, tol 7.3 %. Within a run the
  // scale factor does not change.
  const ImuErrorModel m = load_imu_preset(kConfigDir + "/imu/hg1700.yaml");
  const int runs = 2000;
  double sg = 0.0, sa = 0.0;
  for (int r = 0; r < runs; ++r) {
    ImuSimulator sim(m, 5000 + r);
    const Eigen::Vector3d g = sim.gyro_scale_factor();
    sim.corrupt(zero_sample(0.01, 0.01));
    sim.corrupt(zero_sample(0.02, 0.01));
    ASSERT_EQ(sim.gyro_scale_factor(), g);
    sg += g.squaredNorm();
    sa += sim.accel_scale_factor().squaredNorm();
  }
  const double n = 3.0 * runs;
  const double tol = 4.0 * std::sqrt(2.0 / n);
  EXPECT_NEAR(sg / n / (m.gyro_scale_factor_sigma * m.gyro_scale_factor_sigma), 1.0, tol);
  EXPECT_NEAR(sa / n / (m.accel_scale_factor_sigma * m.accel_scale_factor_sigma), 1.0, tol);
}

TEST(InsGaussMarkov, ExactStepKeepsStationaryVarianceForAnyDt) {
  // The exact discretisation: phi^2 sigma^2 + var(w) == sigma^2 to rounding, for dt/tau from
  // 1e-7 (IMU rate against hours, where 1 - exp() would lose half the digits) to 10.
  for (double ratio : {1e-7, 1e-3, 0.1, 1.0, 10.0}) {
    const GaussMarkovStep s = gauss_markov_step(2.0, 100.0, ratio * 100.0);
    EXPECT_DOUBLE_EQ(s.phi, std::exp(-ratio));
    EXPECT_NEAR(s.phi * s.phi * 4.0 + s.drive_sigma * s.drive_sigma, 4.0, 1e-14);
    EXPECT_NEAR(s.drive_sigma * s.drive_sigma / (4.0 * -std::expm1(-2.0 * ratio)), 1.0, 1e-14);
  }
}

}  // namespace
}  // namespace prenav::ins
