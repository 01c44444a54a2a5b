// Cost of the truth: one trajectory query (lead, wing) and one ideal IMU sample (4 queries).
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/dynamics/truth.hpp>
#include <prenav/geo/units.hpp>

#include <benchmark/benchmark.h>

#include <memory>

using prenav::geo::kDegToRad;

namespace {

using namespace prenav::dynamics;

std::shared_ptr<const LevelFlight> lead() {
  LevelFlightConfig c;
  c.bank_rad = 30.0 * kDegToRad;
  c.duration_s = 600.0;
  return std::make_shared<LevelFlight>(c);
}

void BM_LevelFlightConstruct600s(benchmark::State& state) {
  LevelFlightConfig c;
  c.bank_rad = 30.0 * kDegToRad;
  c.duration_s = 600.0;
  for (auto _ : state) benchmark::DoNotOptimize(LevelFlight(c));
}
BENCHMARK(BM_LevelFlightConstruct600s);

void BM_LeadMotion(benchmark::State& state) {
  const auto l = lead();
  double t = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(l->motion(t));
    t = t < 500.0 ? t + 0.01 : 0.0;
  }
}
BENCHMARK(BM_LeadMotion);

void BM_WingMotionInTransition(benchmark::State& state) {
  const Formation wing(lead(), FormationGeometry{},
                       FormationSchedule::transition(0.0, 500.0, FormationPosition::kPrecontact,
                                                     FormationPosition::kContact));
  double t = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(wing.motion(t));
    t = t < 500.0 ? t + 0.01 : 0.0;
  }
}
BENCHMARK(BM_WingMotionInTransition);

void BM_IdealImuWing(benchmark::State& state) {
  const Formation wing(lead(), FormationGeometry{},
                       FormationSchedule::hold(FormationPosition::kPrecontact));
  double t = 1.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ideal_imu(wing, t, 0.01));
    t = t < 500.0 ? t + 0.01 : 1.0;
  }
}
BENCHMARK(BM_IdealImuWing);

}  // namespace
