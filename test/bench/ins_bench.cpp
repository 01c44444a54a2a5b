// Throughput of the ins stage: strapdown mechanization steps and simulated IMU samples per
// second (items_per_second).
#include <prenav/geo/earth.hpp>
#include <prenav/geo/rotation.hpp>
#include <prenav/ins/imu_model.hpp>
#include <prenav/ins/imu_simulator.hpp>
#include <prenav/ins/strapdown.hpp>

#include <benchmark/benchmark.h>

#include <string>

namespace {

using prenav::ins::ImuSample;
using prenav::ins::NavState;

NavState initial_state() {
  NavState s;
  s.p_eb_e = prenav::geo::lla_to_ecef({0.7, -1.4, 3000.0});
  s.C_b_e = prenav::geo::C_n_e(0.7, -1.4) * prenav::geo::euler_to_dcm({0.05, 0.1, 0.3});
  s.v_eb_e = s.C_b_e * Eigen::Vector3d(200.0, 0.0, 0.0);
  return s;
}

void BM_StrapdownStep(benchmark::State& bench) {
  const double dt = 0.01;
  prenav::ins::Strapdown ins(initial_state());
  ImuSample imu = ImuSample::from_rates(0.0, dt, {0.01, -0.02, 0.05}, {0.3, 0.1, -9.81});
  for (auto _ : bench) {
    imu.t_s += dt;
    benchmark::DoNotOptimize(ins.step(imu));
  }
  bench.SetItemsProcessed(bench.iterations());
}
BENCHMARK(BM_StrapdownStep);

void BM_ImuSimulatorCorrupt(benchmark::State& bench) {
  const auto model =
      prenav::ins::load_imu_preset(std::string(PRENAV_SOURCE_DIR) + "/config/imu/hg1700.yaml");
  prenav::ins::ImuSimulator sim(model, 1);
  const double dt = model.sample_interval_s;
  ImuSample ideal = ImuSample::from_rates(0.0, dt, {0.01, -0.02, 0.05}, {0.3, 0.1, -9.81});
  for (auto _ : bench) {
    ideal.t_s += dt;
    benchmark::DoNotOptimize(sim.corrupt(ideal));
  }
  bench.SetItemsProcessed(bench.iterations());
}
BENCHMARK(BM_ImuSimulatorCorrupt);

void BM_SimulateAndMechanize(benchmark::State& bench) {
  const auto model =
      prenav::ins::load_imu_preset(std::string(PRENAV_SOURCE_DIR) + "/config/imu/hg1700.yaml");
  prenav::ins::ImuSimulator sim(model, 1);
  prenav::ins::Strapdown ins(initial_state());
  const double dt = model.sample_interval_s;
  ImuSample ideal = ImuSample::from_rates(0.0, dt, {0.01, -0.02, 0.05}, {0.3, 0.1, -9.81});
  for (auto _ : bench) {
    ideal.t_s += dt;
    benchmark::DoNotOptimize(ins.step(sim.corrupt(ideal)));
  }
  bench.SetItemsProcessed(bench.iterations());
}
BENCHMARK(BM_SimulateAndMechanize);

}  // namespace
