// Evidence against the prior (issue 20, section 4; filter::IntegrityConfig::agree_frames): a
// run of gated frames that agree with each other - each passes the gate against the estimate
// the earlier ones made once the prior is widened by P0 - re-initialises the filter, and the
// gated frames are revised to accepted; gated frames that disagree with each other change
// nothing, and agree_frames 0 turns the rule off.
#include <prenav/nav/navigator.hpp>
#include <prenav/nav/outputs.hpp>

#include <gtest/gtest.h>

#include "nav/nav_rig.hpp"
#include <cmath>
#include <vector>

namespace prenav::nav {
namespace {

using testing::frame;
using testing::make;
using testing::Oracle;
using testing::truth;

// The oracle's measurement from frame `from_s` on moved by `step` (camera frame) - alternately
// +step and -step when `alternate` - as if the tanker had moved where the prior does not
// expect it (or, alternating, as faults that do not agree with each other would).
class Stepped final : public FrameMeasurer {
 public:
  Stepped(double from_s, const geo::Vec6& step, bool alternate)
      : from_s_(from_s), step_(step), alternate_(alternate) {}
  update::UpdateResult measure(const geo::RelativePose& p, const geo::Mat6& prior, const cv::Mat& f,
                               double t_s) override {
    update::UpdateResult r = Oracle().measure(p, prior, f, t_s);
    if (t_s >= from_s_) {
      const bool odd = (std::lround(t_s - from_s_) % 2) == 1;
      r.measurement.pose = r.measurement.pose.boxplus(alternate_ && odd ? -step_ : step_);
    }
    return r;
  }

 private:
  double from_s_;
  geo::Vec6 step_;
  bool alternate_;
};

// 5 m lateral in the camera frame: after two oracle frames the prior's lateral sigma is
// centimetres, and it grows to well under a metre in the five seconds of refused frames the
// tests run (the lead model's velocity and attitude noise), so the step stays far beyond the
// 22.46 gate; against the prior widened by Table 4.2's P0 (5 m per axis on each of the two
// bodies, 7 m relative) it is under one sigma.
geo::Vec6 lateral_step() { return (geo::Vec6() << 5.0, 0.0, 0.0, 0.0, 0.0, 0.0).finished(); }

struct Flight {
  std::vector<FrameReport> live;     // the report of each frame when it was fed
  std::vector<FrameReport> revised;  // revisions the frame callback reported
  Solution last;
  Health health;
};

Flight fly(NavigatorConfig c, FrameMeasurer* m, int seconds) {
  RelativeNavigator nav = make(c, {}, m);
  Flight run;
  nav.set_frame_callback([&run](const FrameReport& r) {
    if (r.revised) run.revised.push_back(r);
  });
  for (int second = 1; second <= seconds; ++second) {
    for (int k = (second - 1) * 100 + 1; k <= second * 100; ++k) nav.feed_imu(truth().imu(k));
    run.live.push_back(nav.feed_frame(second, frame(second)));
  }
  run.last = nav.solution();
  run.health = nav.health();
  return run;
}

TEST(NavigatorEvidence, GatedFramesThatAgreeReinitialiseTheFilter) {
  const NavigatorConfig c = testing::config(WorkerMode::kSynchronous);
  ASSERT_EQ(c.filter.integrity.agree_frames, 3);
  Stepped m(3.0, lateral_step(), false);
  const Flight run = fly(c, &m, 8);
  ASSERT_EQ(run.live.size(), 8u);
  EXPECT_EQ(run.live[0].outcome, FrameOutcome::kAccepted);
  EXPECT_EQ(run.live[1].outcome, FrameOutcome::kAccepted);
  // Frames 3 and 4 refused when they came; the third of the run agreed with the other two.
  EXPECT_EQ(run.live[2].outcome, FrameOutcome::kGated) << run.live[2].nis;
  EXPECT_EQ(run.live[3].outcome, FrameOutcome::kGated) << run.live[3].nis;
  EXPECT_EQ(run.live[4].outcome, FrameOutcome::kAccepted);
  EXPECT_EQ(run.health.counts.reinitialised, 1);
  // A reset of the estimate: MAVLink's reset_counter counts it.
  EXPECT_EQ(run.health.reacquisitions, 1);
  EXPECT_EQ(to_mavlink_odometry(run.last, OdometrySubject::kTankerFromReceiver).reset_counter, 1);
  // ... and frames 3 and 4 were revised to accepted (each once).
  ASSERT_EQ(run.revised.size(), 2u);
  EXPECT_EQ(run.revised[0].capture_t_s, 3.0);
  EXPECT_EQ(run.revised[1].capture_t_s, 4.0);
  for (const FrameReport& r : run.revised) EXPECT_EQ(r.outcome, FrameOutcome::kAccepted);
  // After it, the ordinary gate accepts the stepped frames.
  for (int k = 5; k < 8; ++k) {
    EXPECT_EQ(run.live[static_cast<std::size_t>(k)].outcome, FrameOutcome::kAccepted) << k + 1;
    EXPECT_LE(run.live[static_cast<std::size_t>(k)].nis, c.filter.integrity.gate_nis) << k + 1;
  }
  // The estimate follows the frames, inside its own covariance: a consistent filter leaves
  // an axis beyond 5 sigma with probability 6e-7 (six axes, 4e-6).
  const geo::RelativePose world = truth().pose(8.0).boxplus(lateral_step());
  const geo::Vec6 e = run.last.camera.boxminus(world);
  for (int k = 0; k < 6; ++k) {
    EXPECT_LE(std::abs(e(k)), 5.0 * std::sqrt(run.last.cov_camera(k, k))) << k;
  }
}

TEST(NavigatorEvidence, GatedFramesThatDisagreeAreNoEvidence) {
  const NavigatorConfig c = testing::config(WorkerMode::kSynchronous);
  Stepped m(3.0, lateral_step(), true);
  const Flight run = fly(c, &m, 7);
  // +5 m, -5 m, ...: 10 m apart. The first of a run passes against the widened prior and the
  // second too (the first cannot observe the velocity), but the third lies 20 m from the
  // motion the two make: each run of three is tried and fails, and every frame stays gated
  // (up to the fifth, after which the re-acquisition widens the gate).
  for (int k = 2; k < 7; ++k) {
    EXPECT_EQ(run.live[static_cast<std::size_t>(k)].outcome, FrameOutcome::kGated)
        << k + 1 << " NIS " << run.live[static_cast<std::size_t>(k)].nis;
  }
  EXPECT_EQ(run.health.counts.reinitialised, 0);
  EXPECT_TRUE(run.revised.empty());
  // The estimate stays with the truth, which the prior had right.
  const geo::Vec6 e = run.last.camera.boxminus(truth().pose(7.0));
  EXPECT_LE(std::abs(e(0)), 5.0 * std::sqrt(run.last.cov_camera(0, 0)));
}

TEST(NavigatorEvidence, AgreeFramesZeroTurnsTheRuleOff) {
  NavigatorConfig c = testing::config(WorkerMode::kSynchronous);
  c.filter.integrity.agree_frames = 0;
  Stepped m(3.0, lateral_step(), false);
  const Flight run = fly(c, &m, 7);
  // Up to the re-acquisition's widened gate (reacquire_after 5 rejections), all refused.
  for (int k = 2; k < 7; ++k) {
    EXPECT_EQ(run.live[static_cast<std::size_t>(k)].outcome, FrameOutcome::kGated)
        << k + 1 << " NIS " << run.live[static_cast<std::size_t>(k)].nis;
  }
  EXPECT_EQ(run.health.counts.reinitialised, 0);
}

}  // namespace
}  // namespace prenav::nav
