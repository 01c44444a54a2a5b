// Throughput of the relative-navigation EKF: IMU propagate steps, covariance (Van Loan)
// steps and relative-pose updates per second.
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/filter/ekf.hpp>
#include <prenav/filter/model.hpp>
#include <prenav/ins/imu_model.hpp>

#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

namespace {

using namespace prenav;  // NOLINT(google-build-using-namespace): benchmark file

struct Setup {
  std::shared_ptr<dynamics::LevelFlight> lead;
  std::shared_ptr<dynamics::Formation> wing;
  filter::FilterConfig config;
  filter::NominalState x0;
  std::vector<ins::ImuSample> imu;  // 10 s of ideal samples
};

Setup make_setup(double imu_rate_hz, double filter_rate_hz) {
  Setup s;
  dynamics::LevelFlightConfig lc;
  lc.duration_s = 100.0;
  s.lead = std::make_shared<dynamics::LevelFlight>(lc);
  s.wing = std::make_shared<dynamics::Formation>(
      s.lead, dynamics::FormationGeometry{},
      dynamics::FormationSchedule::hold(dynamics::FormationPosition::kPrecontact));
  s.config.imu = ins::load_imu_preset(PRENAV_SOURCE_DIR "/config/imu/hg1700.yaml");
  s.config.filter_rate_hz = filter_rate_hz;
  s.x0 = filter::nominal_from(s.wing->at(0.0).nav_state(), s.lead->at(0.0).nav_state());
  const double dt = 1.0 / imu_rate_hz;
  for (int k = 1; k <= static_cast<int>(10.0 * imu_rate_hz); ++k) {
    s.imu.push_back(dynamics::ideal_imu(*s.wing, k * dt, dt));
  }
  return s;
}

// One IMU sample through propagate(): mechanization, lead model and, every
// imu_rate / filter_rate samples, one Van Loan covariance step (amortised over the samples).
void BM_Propagate(benchmark::State& state) {
  const double imu_rate = static_cast<double>(state.range(0));
  const double filter_rate = static_cast<double>(state.range(1));
  const Setup s = make_setup(imu_rate, filter_rate);
  filter::RelativeNavFilter f(s.config, s.x0);
  std::size_t k = 0;
  for (auto _ : state) {
    if (k == s.imu.size()) {
      state.PauseTiming();
      f = filter::RelativeNavFilter(s.config, s.x0);
      k = 0;
      state.ResumeTiming();
    }
    f.propagate(s.imu[k++]);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Propagate)->Args({100, 10})->Args({256, 10})->Args({100, 100})->Args({100, 1});

// One covariance step alone: F, G at the nominal and the 48x48 Van Loan exponential.
void BM_CovarianceStep(benchmark::State& state) {
  const Setup s = make_setup(100.0, 10.0);
  filter::Mat24 F;
  filter::Mat24x18 G;
  filter::Mat24 Phi;
  filter::Mat24 Qd;
  const filter::Vec18 q = s.config.noise_psd();
  for (auto _ : state) {
    filter::error_dynamics(s.x0, filter::Vec3(0.0, 0.0, -9.8), s.config, F, G);
    filter::van_loan(F, G, q, 0.1, Phi, Qd);
    benchmark::DoNotOptimize(Qd.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_CovarianceStep);

// One relative-pose update (the covariance already at the measurement time).
void BM_Update(benchmark::State& state) {
  const Setup s = make_setup(100.0, 10.0);
  filter::RelativeNavFilter f(s.config, s.x0);
  geo::RelativePoseMeasurement z;
  z.pose = f.predicted_measurement();
  z.R = (filter::Vec6() << 0.01, 0.01, 0.25, 3e-5, 3e-5, 3e-5).finished().asDiagonal();
  for (auto _ : state) {
    benchmark::DoNotOptimize(f.update(z));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Update);

}  // namespace
