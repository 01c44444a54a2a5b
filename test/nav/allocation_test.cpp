// feed_imu(), poll() and solution() of the navigator do no heap allocation after construction
// (nav/navigator.hpp), also while they apply the worker's results by re-propagation: this
// executable replaces the global operator new with a version that counts the allocations of
// the thread that asks (the worker thread allocates as it likes: the image update does).
#include <prenav/nav/navigator.hpp>

#include <gtest/gtest.h>

#include "nav/nav_rig.hpp"
#include <cstdlib>
#include <new>

namespace {
thread_local bool t_counting = false;
thread_local long t_allocations = 0;
void* counted(std::size_t size) {
  if (t_counting) ++t_allocations;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t size) { return counted(size); }
void* operator new[](std::size_t size) { return counted(size); }
void* operator new(std::size_t size, std::align_val_t al) {
  if (t_counting) ++t_allocations;
  const auto a = static_cast<std::size_t>(al);
  if (void* p = std::aligned_alloc(a, (size + a - 1) / a * a)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace prenav::nav {
namespace {

using testing::frame;
using testing::kImuDt_s;
using testing::Oracle;
using testing::truth;

TEST(NavigatorAllocation, FeedImuPollAndSolutionDoNotAllocateWhileResultsComeIn) {
  NavigatorConfig c = testing::config(WorkerMode::kThread);
  RelativeNavigator nav = testing::make(c, testing::factory_of(Oracle(0.02)));
  // Samples and frames prepared outside the counted windows.
  std::vector<ins::ImuSample> imu;
  for (int k = 1; k <= 1000; ++k) imu.push_back(truth().imu(k));
  std::vector<cv::Mat> frames;
  for (int s = 1; s <= 10; ++s) frames.push_back(frame(s));
  double sink = 0.0;
  long during = 0;
  for (int k = 1; k <= 1000; ++k) {
    t_counting = true;
    nav.feed_imu(imu[static_cast<std::size_t>(k - 1)]);  // applies finished results
    nav.poll();
    const Solution s = nav.solution();
    t_counting = false;
    during += t_allocations;
    t_allocations = 0;
    sink += s.relative.p_LW_W_m.x() + s.cov_camera(0, 0);
    // A frame every second (feed_frame may allocate; not counted), and a little wall time for
    // the worker so that results arrive between samples.
    if (k % 100 == 0) nav.feed_frame(k * kImuDt_s, frames[static_cast<std::size_t>(k / 100 - 1)]);
    if (k % 10 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(3));
  }
  nav.flush();
  EXPECT_EQ(during, 0) << "heap allocations in feed_imu / poll / solution";
  // The results were applied inside the counted calls, most of them by re-propagation.
  EXPECT_GE(nav.health().counts.accepted, 9);
  EXPECT_GE(nav.delayed_updates(), 5);
  EXPECT_TRUE(std::isfinite(sink));
  // The counter works: a vector allocates.
  t_counting = true;
  std::vector<double> v(10);
  t_counting = false;
  EXPECT_GT(t_allocations, 0);
  EXPECT_EQ(v.size(), 10u);
}

}  // namespace
}  // namespace prenav::nav
