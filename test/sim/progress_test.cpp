// The progress bar's text: run count, elapsed time and ETA.
#include <prenav/sim/progress.hpp>

#include <gtest/gtest.h>

namespace prenav::sim {
namespace {

TEST(ProgressBar, ShowsCountAndEta) {
  EXPECT_EQ(ProgressBar::text(3, 30, 12.0, "runs", 10), "[#.........] 3/30 runs  0:12  ETA 1:48");
  EXPECT_EQ(ProgressBar::text(30, 30, 125.0, "runs", 4), "[####] 30/30 runs  2:05");
}

}  // namespace
}  // namespace prenav::sim
