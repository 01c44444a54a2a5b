// The navigator's contract (nav/navigator.hpp): delayed frames applied at their capture time,
// in any order, leave the estimate of frames applied on time; the worker thread with a slow
// image update, under each frame policy; an overrun worker and a frame older than the history;
// IMU gaps and refused samples; re-acquisition after K rejections and its reset counter.
#include <prenav/nav/navigator.hpp>
#include <prenav/nav/outputs.hpp>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "nav/nav_rig.hpp"
#include <atomic>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace prenav::nav {
namespace {

using testing::Blind;
using testing::factory_of;
using testing::frame;
using testing::kImuDt_s;
using testing::make;
using testing::Oracle;
using testing::truth;

// Bit for bit: the same arithmetic on the same inputs.
void expect_same(const Solution& a, const Solution& b) {
  EXPECT_EQ(a.t_s, b.t_s);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(a.relative.p_LW_W_m(k), b.relative.p_LW_W_m(k)) << "axis " << k;
    for (int j = 0; j < 3; ++j) EXPECT_EQ(a.relative.C_L_W(k, j), b.relative.C_L_W(k, j));
  }
  for (int k = 0; k < 6; ++k) EXPECT_EQ(a.relative.cov_W(k, k), b.relative.cov_W(k, k));
  EXPECT_EQ(a.health.counts.accepted, b.health.counts.accepted);
}

// 11 s of IMU at 100 Hz; `feed` decides which frames are fed when.
template <typename Feed>
Solution run(RelativeNavigator& nav, Feed&& feed) {
  for (int k = 1; k <= 1100; ++k) {
    EXPECT_EQ(nav.feed_imu(truth().imu(k)), ImuStatus::kOk);
    feed(nav, k);
  }
  nav.flush();
  return nav.solution(CovarianceAt::kNow);
}

TEST(Navigator, DelayedFramesOutOfOrderLeaveTheOnTimeEstimate) {
  const NavigatorConfig c = testing::config(WorkerMode::kSynchronous);
  RelativeNavigator on_time = make(c, factory_of(Oracle()));
  const Solution a = run(on_time, [](RelativeNavigator& n, int k) {
    if (k % 100 == 0 && k <= 1000) {
      EXPECT_EQ(n.feed_frame(k * kImuDt_s, frame(k * kImuDt_s)).outcome, FrameOutcome::kAccepted);
    }
  });
  EXPECT_EQ(a.health.counts.accepted, 10);
  // The same frames, each delivered 0.35 s late, and every pair swapped: frame 2 s arrives at
  // 2.35 s, frame 1 s at 2.45 s - after the later one - and so on.
  RelativeNavigator late = make(c, factory_of(Oracle()));
  std::vector<FrameOutcome> outcomes;
  late.set_frame_callback([&](const FrameReport& r) {
    if (!r.revised) outcomes.push_back(r.outcome);
  });
  const Solution b = run(late, [](RelativeNavigator& n, int k) {
    const int second = k / 100, rest = k % 100;
    if (second % 2 == 0 && second >= 2 && rest == 35) n.feed_frame(second, frame(second));
    if (second % 2 == 0 && second >= 2 && rest == 45) n.feed_frame(second - 1, frame(second - 1));
  });
  ASSERT_EQ(outcomes.size(), 10u);
  for (FrameOutcome o : outcomes) EXPECT_EQ(o, FrameOutcome::kAccepted);
  EXPECT_EQ(late.delayed_updates(), 10);
  // A delay of 0.35-0.45 s at 100 Hz: re-propagations of 35 to 145 samples (a frame inserted
  // before the previous one re-propagates through both).
  EXPECT_GE(late.max_repropagated_samples(), 145u);
  expect_same(a, b);
}

TEST(Navigator, WorkerWithASlowUpdateQueuesAFrameAndEndsWithTheSynchronousEstimate) {
  // 0.15 s per frame, frames every 0.1 s of IMU time fed as fast as the loop runs: the worker
  // is always busy. queue_one keeps one waiting frame and drops the rest; each waiting frame
  // is measured from the prior with every earlier result in.
  NavigatorConfig c = testing::config(WorkerMode::kThread);
  c.frame_policy = FramePolicy::kQueueOne;
  RelativeNavigator nav = make(c, factory_of(Oracle(0.15)));
  std::vector<std::pair<double, FrameOutcome>> reports;
  nav.set_frame_callback(
      [&](const FrameReport& r) { reports.emplace_back(r.capture_t_s, r.outcome); });
  for (int k = 1; k <= 300; ++k) {
    nav.feed_imu(truth().imu(k));
    if (k % 10 == 0) nav.feed_frame(k * kImuDt_s, frame(k * kImuDt_s));
    if (k % 100 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  nav.flush();
  const Solution threaded = nav.solution(CovarianceAt::kNow);
  // The same measurements applied synchronously at their capture times.
  RelativeNavigator sync = make(testing::config(WorkerMode::kSynchronous), factory_of(Oracle()));
  std::size_t next = 0;
  std::vector<std::pair<double, FrameOutcome>> accepted;
  for (const auto& r : reports) {
    if (r.second == FrameOutcome::kAccepted) accepted.push_back(r);
  }
  ASSERT_GE(accepted.size(), 2u);
  EXPECT_GT(nav.health().frames_dropped_busy, 0);
  EXPECT_EQ(static_cast<int>(accepted.size()) + nav.health().frames_dropped_busy, 30);
  for (int k = 1; k <= 300; ++k) {
    sync.feed_imu(truth().imu(k));
    if (next < accepted.size() && std::abs(accepted[next].first - k * kImuDt_s) < 1e-9) {
      sync.feed_frame(k * kImuDt_s, frame(k * kImuDt_s));
      ++next;
    }
  }
  EXPECT_EQ(next, accepted.size());
  expect_same(threaded, sync.solution(CovarianceAt::kNow));
}

TEST(Navigator, DropPoliciesRefuseFramesWhileTheWorkerIsBusy) {
  for (FramePolicy p : {FramePolicy::kDropNewest, FramePolicy::kDropOldest}) {
    NavigatorConfig c = testing::config(WorkerMode::kThread);
    c.frame_policy = p;
    std::atomic<int> calls{0};
    RelativeNavigator nav = make(c, factory_of(Oracle(0.3, &calls)));
    std::vector<FrameReport> dropped;
    nav.set_frame_callback([&](const FrameReport& r) {
      if (r.outcome == FrameOutcome::kDroppedBusy) dropped.push_back(r);
    });
    // Three frames within the first one's 0.3 s.
    for (int k = 1; k <= 30; ++k) {
      nav.feed_imu(truth().imu(k));
      if (k % 10 == 0) nav.feed_frame(k * kImuDt_s, frame(k * kImuDt_s));
    }
    nav.flush();
    // drop_newest: frames 2 and 3 dropped, 1 measured. drop_oldest: frame 2 waits, then gives
    // way to frame 3; 1 and 3 measured.
    const bool newest = p == FramePolicy::kDropNewest;
    ASSERT_EQ(dropped.size(), newest ? 2u : 1u) << io::name_of(kFramePolicyNames, p);
    EXPECT_EQ(dropped.front().capture_t_s, 0.2);
    EXPECT_EQ(calls.load(), newest ? 1 : 2);
    EXPECT_EQ(nav.health().counts.accepted, newest ? 1 : 2);
    // Dropped frames are no rejections: the tracker did not lose the tanker.
    EXPECT_EQ(nav.health().consecutive_rejections, 0);
  }
}

TEST(Navigator, AnOverrunWorkerAndAFrameOlderThanTheHistoryAreRefusedNotApplied) {
  NavigatorConfig c = testing::config(WorkerMode::kThread);
  c.history_s = 0.5;
  RelativeNavigator nav = make(c, factory_of(Oracle(1.0)));
  std::vector<FrameReport> reports;
  nav.set_frame_callback([&](const FrameReport& r) { reports.push_back(r); });
  for (int k = 1; k <= 100; ++k) nav.feed_imu(truth().imu(k));
  // Captured 0.8 s ago: before the 0.5 s history.
  EXPECT_EQ(nav.feed_frame(0.2, frame(0.2)).outcome, FrameOutcome::kTooOld);
  EXPECT_EQ(nav.health().frames_too_old, 1);
  // Captured now, measured for 1 s while the IMU runs on for 2 s: the capture leaves the
  // history before the result comes.
  EXPECT_EQ(nav.feed_frame(1.0, frame(1.0)).outcome, FrameOutcome::kPending);
  for (int k = 101; k <= 300; ++k) {
    nav.feed_imu(truth().imu(k));
    if (k % 20 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  nav.flush();
  ASSERT_EQ(reports.size(), 2u);
  EXPECT_EQ(reports[1].outcome, FrameOutcome::kTooLate);
  EXPECT_EQ(nav.health().results_too_late, 1);
  EXPECT_EQ(nav.health().counts.accepted, 0);
  EXPECT_EQ(nav.frames_pending(), 0);
}

TEST(Navigator, ImuGapsAreBridgedAndBadSamplesRefused) {
  NavigatorConfig c = testing::config(WorkerMode::kSynchronous);
  c.has_image = false;
  RelativeNavigator nav = make(c, {});
  int gaps = 0;
  for (int k = 1; k <= 500; ++k) {
    if (k > 200 && k <= 205) continue;  // 50 ms without samples
    gaps += nav.feed_imu(truth().imu(k)) == ImuStatus::kGap;
  }
  EXPECT_EQ(gaps, 1);
  EXPECT_EQ(nav.health().imu_gaps, 1);
  // Straight and level flight has constant rates: holding the next sample's rates over the
  // gap is what the truth did, so the free-inertial estimate stays at the truth (an ideal IMU
  // through the mechanization reproduces the truth to 2e-7 m over 60 s; README).
  const filter::RelativeNavSolution tru = filter::relative_solution(truth().at(5.0));
  const Solution s = nav.solution(CovarianceAt::kNow);
  EXPECT_LT((s.relative.p_LW_W_m - tru.p_LW_W_m).norm(), 1e-4);
  // Out of order, repeated and not finite: refused, the estimate untouched.
  ins::ImuSample old = truth().imu(400);
  EXPECT_EQ(nav.feed_imu(old), ImuStatus::kOutOfOrder);
  ins::ImuSample bad = truth().imu(501);
  bad.dv_ib_b.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(nav.feed_imu(bad), ImuStatus::kNonFinite);
  bad = truth().imu(501);
  bad.dt_s = 0.0;
  EXPECT_EQ(nav.feed_imu(bad), ImuStatus::kNonFinite);
  // Increments over 1e9 s stamped 10 ms after the previous sample (issue 21, N6: accepted
  // before, the state ran to 1e32 m); half an interval of timestamp jitter is still taken.
  bad = truth().imu(501);
  bad.dt_s = 1e9;
  EXPECT_EQ(nav.feed_imu(bad), ImuStatus::kBadInterval);
  bad.dt_s = kImuDt_s * 1.6;
  EXPECT_EQ(nav.feed_imu(bad), ImuStatus::kBadInterval);
  EXPECT_EQ(nav.health().imu_refused, 5);
  EXPECT_EQ(nav.solution().t_s, 5.0);
  const filter::RelativeNavSolution before = nav.solution().relative;
  bad.dt_s = kImuDt_s * 1.4;  // jitter: taken
  EXPECT_EQ(nav.feed_imu(bad), ImuStatus::kOk);
  EXPECT_TRUE(nav.solution().relative.p_LW_W_m.allFinite());
  EXPECT_LT((nav.solution().relative.p_LW_W_m - before.p_LW_W_m).norm(), 1.0);
}

// A query never changes the estimate (issue 21: solution(kNow) used to take the pending
// covariance step on the live filter, which split the filter period and moved later estimates
// by up to 2.1 mm). The same samples and frames, with and without queries at random samples
// (fixed seed), marks among them: every later solution bit for bit the same.
TEST(Navigator, QueriesAtAnyTimeNeverChangeTheEstimate) {
  const NavigatorConfig c = testing::config(WorkerMode::kSynchronous);
  const auto feed = [](RelativeNavigator& n, int k) {
    if (k % 100 == 50 && k <= 1000) n.feed_frame(k * kImuDt_s, frame(k * kImuDt_s));
  };
  RelativeNavigator quiet = make(c, factory_of(Oracle()));
  std::vector<Solution> a;
  for (int k = 1; k <= 1100; ++k) {
    ASSERT_EQ(quiet.feed_imu(truth().imu(k)), ImuStatus::kOk);
    feed(quiet, k);
    a.push_back(quiet.solution());
  }
  RelativeNavigator asked = make(c, factory_of(Oracle()));
  std::mt19937 rng(21);
  std::bernoulli_distribution ask(0.3);
  int queries = 0;
  for (int k = 1; k <= 1100; ++k) {
    ASSERT_EQ(asked.feed_imu(truth().imu(k)), ImuStatus::kOk);
    if (ask(rng)) {
      asked.solution(CovarianceAt::kNow, ask(rng) ? k : -1);
      ++queries;
    }
    feed(asked, k);
    if (ask(rng)) {
      asked.solution(CovarianceAt::kNow);
      ++queries;
    }
    const Solution b = asked.solution();
    expect_same(a[static_cast<std::size_t>(k - 1)], b);
    ASSERT_EQ(a[static_cast<std::size_t>(k - 1)].covariance_t_s, b.covariance_t_s) << k;
    if (::testing::Test::HasFailure()) FAIL() << "first difference at sample " << k;
  }
  EXPECT_GT(queries, 500);
  EXPECT_EQ(a.back().health.counts.accepted, 10);
  // A query's covariance is the live one stepped to the present: a full step from the last one.
  const Solution now = asked.solution(CovarianceAt::kNow);
  EXPECT_EQ(now.covariance_t_s, now.t_s);
}

// A start the filter cannot take is refused by the constructor, naming what is wrong (issue
// 21, N7: a NaN state and a negative variance were accepted and gave NaN solutions).
TEST(Navigator, AnInitialStateOrCovarianceThatCannotBeIsRefused) {
  NavigatorConfig c = testing::config(WorkerMode::kSynchronous);
  c.has_image = false;
  const filter::Mat24 P0 = c.filter.initial_covariance();
  const auto refused = [&](const filter::NominalState& x, const filter::Mat24& P,
                           const std::string& says) {
    try {
      RelativeNavigator nav(c, x, P);
      ADD_FAILURE() << "accepted; expected a refusal saying '" << says << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
  };
  filter::NominalState x = truth().at(0.0);
  x.wing.p_eb_e.x() = std::numeric_limits<double>::quiet_NaN();
  refused(x, P0, "must be finite");
  x = truth().at(0.0);
  x.lead.rpy_rad.z() = std::numeric_limits<double>::infinity();
  refused(x, P0, "must be finite");
  x = truth().at(0.0);
  x.wing.C_b_e *= 2.0;
  refused(x, P0, "not a rotation");
  x = truth().at(0.0);
  filter::Mat24 P = P0;
  P(3, 3) = -1.0;
  refused(x, P, "P0(3,3)");
  P = P0;
  P(2, 5) = std::numeric_limits<double>::quiet_NaN();
  refused(x, P, "not finite");
  P = P0;
  P(0, 1) = P(1, 0) = 2.0 * std::sqrt(P(0, 0) * P(1, 1));  // correlation 2: not PSD
  refused(x, P, "positive semi-definite");
  P = P0;
  P(0, 1) = 0.5 * std::sqrt(P(0, 0) * P(1, 1));  // one side only
  refused(x, P, "symmetric");
  EXPECT_NO_THROW(RelativeNavigator(c, truth().at(0.0), P0));
}

// The oracle's pose moved by `sigmas` along the first Cholesky column of the prior it is
// handed: an offset whose Mahalanobis length in that prior is exactly `sigmas`.
class Offset final : public FrameMeasurer {
 public:
  explicit Offset(double sigmas) : sigmas_(sigmas) {}
  update::UpdateResult measure(const geo::RelativePose& p, const geo::Mat6& P, const cv::Mat& f,
                               double t) override {
    update::UpdateResult r = Oracle().measure(p, P, f, t);
    const geo::Mat6 L = P.llt().matrixL();
    r.measurement.pose = r.measurement.pose.boxplus(sigmas_ * L.col(0));
    return r;
  }

 private:
  double sigmas_;
};

TEST(Navigator, KRejectionsReacquireWithAWiderPriorAndBumpTheResetCounter) {
  NavigatorConfig c = testing::config(WorkerMode::kSynchronous);
  // An alert limit no protection level of this rig reaches: the alert below is the loss's.
  c.alert_limits.precontact_m = 1e5;
  const int K = c.filter.integrity.reacquire_after;
  const double lambda = c.filter.integrity.reacquire_inflation;
  std::vector<geo::Mat6> priors;
  Oracle oracle(0.0, nullptr, &priors);
  Blind blind;
  // 3 sigmas of the widened prior lambda H P H^T (lambda = 4): after 5 s without updates
  // H P H^T dominates S = H P H^T + R, so the offset's NIS is about lambda 3^2 = 36 through
  // the filter's S, plus the prior's own error (chi2(6), mean 6): above the 22.46 gate; and
  // about 3^2 = 9 (plus 6 / lambda) through the widened S: below it.
  Offset offset(3.0);
  FrameMeasurer* current = &oracle;
  struct Switch final : FrameMeasurer {
    FrameMeasurer** to;
    explicit Switch(FrameMeasurer** t) : to(t) {}
    update::UpdateResult measure(const geo::RelativePose& p, const geo::Mat6& P, const cv::Mat& f,
                                 double t) override {
      return (*to)->measure(p, P, f, t);
    }
  } sw(&current);
  RelativeNavigator nav = make(c, {}, &sw);
  const auto feed_second = [&](int second) {
    for (int k = (second - 1) * 100 + 1; k <= second * 100; ++k) nav.feed_imu(truth().imu(k));
    return nav.feed_frame(second, frame(second)).outcome;
  };
  EXPECT_EQ(feed_second(1), FrameOutcome::kAccepted);
  current = &blind;
  for (int i = 0; i < K; ++i) EXPECT_EQ(feed_second(2 + i), FrameOutcome::kNoTarget);
  EXPECT_TRUE(nav.health().reacquiring);
  EXPECT_EQ(nav.health().consecutive_rejections, K);
  EXPECT_EQ(nav.health().counts.reacquisitions, 1);
  // Lost: the integrity alert is raised within the frame that makes it so, whatever the PL.
  const Solution lost = nav.solution();
  EXPECT_LT(lost.integrity.pl.radial_m, lost.integrity.alert_limit_m);
  EXPECT_TRUE(lost.integrity.alert);
  // 5 s since the last accepted frame, more than the 3 s vision timeout.
  EXPECT_FALSE(nav.solution().health.vision_ok);
  EXPECT_DOUBLE_EQ(nav.solution().health.vision_degraded_s, K - c.vision_timeout_s);
  EXPECT_EQ(to_mavlink_odometry(nav.solution(), OdometrySubject::kTankerFromReceiver).reset_counter,
            0);

  // Re-acquiring: the search's prior is the filter's H P H^T times lambda (the same
  // arithmetic as the solution's camera covariance, so equal to rounding).
  const std::int64_t second = 2 + K;
  for (int k = (second - 1) * 100 + 1; k <= second * 100; ++k) nav.feed_imu(truth().imu(k));
  const geo::Mat6 HPH = nav.solution(CovarianceAt::kNow).cov_camera;
  std::vector<geo::Mat6> offset_priors;
  struct Spy final : FrameMeasurer {
    FrameMeasurer* inner;
    std::vector<geo::Mat6>* seen;
    Spy(FrameMeasurer* i, std::vector<geo::Mat6>* s) : inner(i), seen(s) {}
    update::UpdateResult measure(const geo::RelativePose& p, const geo::Mat6& P, const cv::Mat& f,
                                 double t) override {
      seen->push_back(P);
      return inner->measure(p, P, f, t);
    }
  } spy(&offset, &offset_priors);
  current = &spy;
  const FrameReport rep = nav.feed_frame(static_cast<double>(second), frame(second));
  EXPECT_EQ(rep.outcome, FrameOutcome::kAccepted)
      << "NIS " << rep.nis << " HPH " << HPH.diagonal().transpose();
  ASSERT_EQ(offset_priors.size(), 1u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(offset_priors[0](i, i), lambda * HPH(i, i), 1e-12 * lambda * HPH(i, i));
  }
  // Admitted through the widened gate: a re-acquisition, the reset counter bumped.
  EXPECT_EQ(nav.health().reacquisitions, 1);
  EXPECT_FALSE(nav.health().reacquiring);
  EXPECT_EQ(to_mavlink_odometry(nav.solution(), OdometrySubject::kTankerFromReceiver).reset_counter,
            1);
  // Found again: the alert follows the protection level alone.
  EXPECT_FALSE(nav.solution().integrity.alert);
  EXPECT_TRUE(nav.solution().health.vision_ok);
}

}  // namespace
}  // namespace prenav::nav
