// propagate() and update() (and the getters the image update calls) do no heap allocation:
// this executable replaces the global operator new/delete with counting versions.
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/filter/ekf.hpp>
#include <prenav/ins/imu_model.hpp>
#include <prenav/ins/imu_simulator.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <new>
#include <vector>

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t size, std::align_val_t al) {
  ++g_allocations;
  const std::size_t a = static_cast<std::size_t>(al);
  if (void* p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace prenav::filter {
namespace {

TEST(FilterAllocation, PropagateAndUpdateDoNotAllocate) {
  dynamics::LevelFlightConfig lc;
  lc.duration_s = 30.0;
  auto lead = std::make_shared<dynamics::LevelFlight>(lc);
  const dynamics::Formation wing(
      lead, dynamics::FormationGeometry{},
      dynamics::FormationSchedule::hold(dynamics::FormationPosition::kPrecontact));
  FilterConfig config;
  config.imu = ins::load_imu_preset(PRENAV_SOURCE_DIR "/config/imu/hg1700.yaml");
  NominalState x0 = nominal_from(wing.at(0.0).nav_state(), lead->at(0.0).nav_state());
  // Samples and measurements prepared outside the counted window.
  ins::ImuSimulator sim(config.imu, 3);
  std::vector<ins::ImuSample> imu;
  for (int k = 1; k <= 1000; ++k)
    imu.push_back(sim.corrupt(dynamics::ideal_imu(wing, k * 0.01, 0.01)));
  RelativeNavFilter f(config, x0);
  geo::RelativePoseMeasurement z;
  z.R = (Vec6() << 0.01, 0.01, 0.25, 3e-5, 3e-5, 3e-5).finished().asDiagonal();

  const long before = g_allocations.load();
  double sink = 0.0;
  for (std::size_t k = 0; k < imu.size(); ++k) {
    f.propagate(imu[k]);  // 1000 mechanization steps, 100 Van Loan steps
    if ((k + 1) % 100 == 0) {
      z.t_s = imu[k].t_s;
      z.pose = f.predicted_measurement().boxplus(Vec6::Constant(0.01));
      const Mat6 S_prior = f.measurement_covariance_prior();
      const Mat6x24 H = f.H();
      const UpdateResult r = f.update(z);
      const RelativeNavSolution s = f.state();
      sink += S_prior(0, 0) + H(0, 0) + r.nis + s.cov_W(0, 0) + s.p_LW_n_m.x();
    }
  }
  const long during = g_allocations.load() - before;
  EXPECT_EQ(during, 0) << "heap allocations inside propagate/update";
  EXPECT_TRUE(std::isfinite(sink));
  // The counter works: a vector allocates.
  const long probe = g_allocations.load();
  std::vector<double> v(10);
  EXPECT_GT(g_allocations.load(), probe);
  EXPECT_EQ(v.size(), 10u);
}

}  // namespace
}  // namespace prenav::filter
