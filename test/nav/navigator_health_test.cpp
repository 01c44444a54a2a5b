// The navigator's health as it publishes it (nav/navigator.hpp Health, Solution): vision good
// only within the timeout of an accepted frame (a frame the NIS gate refused is no vision),
// the reset counter counts only the measurements admitted through the widened gate, the
// jitter sigma added to R as a variance, and the lead velocity's covariance block.
#include <prenav/filter/state.hpp>
#include <prenav/nav/navigator.hpp>
#include <prenav/nav/outputs.hpp>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "nav/nav_rig.hpp"
#include <cmath>

namespace prenav::nav {
namespace {

using testing::Blind;
using testing::frame;
using testing::make;
using testing::Oracle;
using testing::truth;

// The oracle's pose moved by `sigmas` along the first Cholesky column of prior + R (prior: the
// search's, H P H^T times the monitor's inflation): its NIS through prior + R - the widened
// gate's S - is sigmas^2, and through the filter's own S = H P H^T + R at least that (the
// inflation is >= 1). 100 sigmas: refused by the 22.46 gate whatever the inflation.
class Gross final : public FrameMeasurer {
 public:
  update::UpdateResult measure(const geo::RelativePose& p, const geo::Mat6& prior, const cv::Mat& f,
                               double t) override {
    update::UpdateResult r = Oracle().measure(p, prior, f, t);
    const geo::Mat6 L = (prior + r.measurement.R).llt().matrixL();
    r.measurement.pose = r.measurement.pose.boxplus(100.0 * L.col(0));
    return r;
  }
};

// Forwards to whichever measurer `to` points at.
struct Switch final : FrameMeasurer {
  FrameMeasurer** to;
  explicit Switch(FrameMeasurer** t) : to(t) {}
  update::UpdateResult measure(const geo::RelativePose& p, const geo::Mat6& P, const cv::Mat& f,
                               double t) override {
    return (*to)->measure(p, P, f, t);
  }
};

// IMU up to `second`, then the frame captured then.
FrameReport feed_second(RelativeNavigator& nav, int second) {
  for (int k = (second - 1) * 100 + 1; k <= second * 100; ++k) nav.feed_imu(truth().imu(k));
  return nav.feed_frame(second, frame(second));
}

// Issue 21 (a frame refused by the NIS gate still counting as vision good survived): vision
// is good while the last accepted frame is at most vision_timeout_s (3 s) old - not before
// any frame was accepted, and not through frames that were measured but refused by the gate.
TEST(NavigatorHealth, VisionIsGoodOnlyWithinTheTimeoutOfAnAcceptedFrame) {
  NavigatorConfig c = testing::config(WorkerMode::kSynchronous);
  // The gross frames all lie 100 sigmas along the same axis: they agree with each other, and
  // the evidence rule would re-initialise on the third (navigator_evidence_test.cpp). Off
  // here, where six refused frames in a row are the subject.
  c.filter.integrity.agree_frames = 0;
  ASSERT_DOUBLE_EQ(c.vision_timeout_s, 3.0);
  Oracle oracle;
  Gross gross;
  FrameMeasurer* current = &oracle;
  Switch sw(&current);
  RelativeNavigator nav = make(c, {}, &sw);
  for (int k = 1; k <= 50; ++k) nav.feed_imu(truth().imu(k));
  // 0.5 s in and no frame yet: no vision (the start counts as a timeout ago).
  EXPECT_FALSE(nav.health().vision_ok);
  EXPECT_EQ(odometry_quality(nav.solution(), c.vision_timeout_s), 0);
  for (int k = 51; k <= 100; ++k) nav.feed_imu(truth().imu(k));
  ASSERT_EQ(nav.feed_frame(1.0, frame(1.0)).outcome, FrameOutcome::kAccepted);
  EXPECT_TRUE(nav.health().vision_ok);
  current = &gross;
  for (int second = 2; second <= 7; ++second) {
    const FrameReport r = feed_second(nav, second);
    ASSERT_EQ(r.outcome, FrameOutcome::kGated) << second << " NIS " << r.nis;
    ASSERT_TRUE(r.measured);
    EXPECT_EQ(nav.health().last_accepted_t_s, 1.0);
    // Within the timeout of the frame at 1 s up to 4 s, degraded after (4 s itself, the
    // boundary, is left to rounding).
    if (second != 4) {
      EXPECT_EQ(nav.health().vision_ok, second < 4) << second;
    }
    EXPECT_NEAR(nav.health().vision_degraded_s, std::max(0.0, second - 1.0 - 3.0), 1e-9);
  }
  EXPECT_EQ(nav.health().counts.gated, 6);
  EXPECT_EQ(nav.health().counts.accepted, 1);
}

// Health::reacquisitions (MAVLink's reset_counter) counts the measurements admitted through
// the widened gate only; a re-acquisition episode (K rejections) that ends with a frame the
// normal gate accepts resets nothing. The oracle's frame after K blind ones is consistent with
// the filter's S: accepted by the normal gate (its NIS is chi2(6)-like, printed on failure).
TEST(NavigatorHealth, AnEpisodeEndedByTheNormalGateIsNoReset) {
  const NavigatorConfig c = testing::config(WorkerMode::kSynchronous);
  const int K = c.filter.integrity.reacquire_after;
  Oracle oracle;
  Blind blind;
  FrameMeasurer* current = &oracle;
  Switch sw(&current);
  RelativeNavigator nav = make(c, {}, &sw);
  ASSERT_EQ(feed_second(nav, 1).outcome, FrameOutcome::kAccepted);
  current = &blind;
  for (int i = 0; i < K; ++i) ASSERT_EQ(feed_second(nav, 2 + i).outcome, FrameOutcome::kNoTarget);
  ASSERT_TRUE(nav.health().reacquiring);
  current = &oracle;
  const FrameReport r = feed_second(nav, 2 + K);
  ASSERT_EQ(r.outcome, FrameOutcome::kAccepted);
  ASSERT_LE(r.nis, c.filter.integrity.gate_nis) << "not through the normal gate";
  EXPECT_FALSE(nav.health().reacquiring);
  EXPECT_EQ(nav.health().counts.reacquisitions, 1);  // the episode
  EXPECT_EQ(nav.health().counts.reacquired, 0);
  EXPECT_EQ(nav.health().reacquisitions, 0);
  EXPECT_EQ(to_mavlink_odometry(nav.solution(), OdometrySubject::kTankerFromReceiver).reset_counter,
            0);
}

// ImageConfig::extra_R_sigma (the frame time jitter's pose sigmas) is added to the search's R
// as a variance: R_kk + sigma_k^2.
TEST(NavigatorHealth, ExtraRSigmaIsAddedAsAVariance) {
  NavigatorConfig c = testing::config(WorkerMode::kSynchronous);
  c.image.extra_R_sigma << 0.1, 0.2, 0.3, 1e-3, 2e-3, 3e-3;
  Oracle oracle;
  RelativeNavigator nav = make(c, {}, &oracle);
  const FrameReport r = feed_second(nav, 1);
  ASSERT_TRUE(r.measured);
  for (int k = 0; k < 6; ++k) {
    const double expected =
        std::pow(testing::oracle_sigma()(k), 2) + std::pow(c.image.extra_R_sigma(k), 2);
    EXPECT_NEAR(r.measurement.R(k, k), expected, 1e-12 * expected) << k;
  }
}

// The published lead velocity's covariance is the filter's lead-velocity block (resolved in
// L, as v_L_L is), not another 3x3 of P.
TEST(NavigatorHealth, LeadVelocityCovarianceIsTheLeadVelocityBlock) {
  const NavigatorConfig c = testing::config(WorkerMode::kSynchronous);
  Oracle oracle;
  RelativeNavigator nav = make(c, {}, &oracle);
  for (int second = 1; second <= 3; ++second) feed_second(nav, second);
  const Solution s = nav.solution(CovarianceAt::kNow);
  const filter::Mat24& P = nav.filter().covariance();
  EXPECT_EQ(s.cov_v_L_L, (P.block<3, 3>(filter::ix::kVelL, filter::ix::kVelL)));
  EXPECT_NE(s.cov_v_L_L, (P.block<3, 3>(filter::ix::kVelW, filter::ix::kVelW)));
  EXPECT_EQ(s.v_L_L_m_per_s, nav.filter().nominal().lead.v_L_L);
}

}  // namespace
}  // namespace prenav::nav
