#pragma once
// RelativeNavigator's implementation (private to src/nav): the history's entries and the
// Impl with its state. Its member functions, one concept a file:
//   navigator_history.cpp   restore points, events, restoring and re-propagating
//   navigator_evidence.cpp  evidence against the prior (IntegrityConfig::agree_frames)
//   navigator_frames.cpp    frames: their place, prior and result; the worker
//   navigator_solution.cpp  the solution and the health
//   navigator.cpp           the measurer and the public face
#include <prenav/nav/navigator.hpp>
#include <prenav/vision/frame_history.hpp>

#include <opencv2/core.hpp>

#include "bounded_deque.hpp"
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

namespace prenav::nav {

namespace detail {

using Clock = std::chrono::steady_clock;
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// A frame is applied after the last IMU sample at or before its capture time, to within this.
inline constexpr double kTimeTolerance_s = 1e-9;

struct ImuEntry {
  std::int64_t seq = 0;  // 1 for the first sample fed
  ins::ImuSample sample;
};

// The filter and the monitor right after IMU sample `seq` and the first `events_in` events
// at seq (0 but where the history had to re-anchor at the present).
struct SnapshotEntry {
  std::int64_t seq = 0;
  double t_s = 0.0;
  std::size_t events_in = 0;
  filter::RelativeNavFilter::Snapshot filter;
  filter::IntegrityMonitor monitor;
};

// Something applied after IMU sample `seq` besides the sample itself, in history order.
struct Event {
  enum Kind : std::uint8_t {
    kMark,    // solution(kNow, mark): revised solutions are reported (the estimate untouched)
    kFrame,   // a camera frame: a covariance step (its prior), then its result once in
    kPose,    // an external pose measurement (feed_pose)
    kRecord,  // a rejection of this class for the monitor
  } kind = kMark;
  std::uint64_t id = 0;  // unique, increasing with insertion
  std::int64_t seq = 0;
  std::int64_t tag = -1;  // kMark: the mark; kFrame: the frame id
  double t_s = 0.0;       // kFrame: capture time
  // kFrame: whether its result is in, and what it is; kPose: the measurement.
  bool filled = false;
  bool has_z = false;
  geo::RelativePoseMeasurement z;
  bool has_record = false;
  filter::UpdateHealth record = filter::UpdateHealth::kSearchFailed;
  // What the frame's report said (kPending until the result is first applied), and the NIS
  // of its measurement the last time it was applied.
  FrameOutcome reported = FrameOutcome::kPending;
  double nis = std::numeric_limits<double>::quiet_NaN();
  // kFrame: the first of a run of gated frames that agreed (IntegrityConfig::agree_frames):
  // applied against the prior widened by P0. tried: the run from it was tried and did not
  // agree (it is not tried again).
  bool reinit = false;
  bool reinit_tried = false;
};

// A frame waiting for the worker (or for the IMU to reach its capture time).
struct WaitingFrame {
  bool used = false;
  std::int64_t frame_id = -1;
  double t_s = 0.0;
  bool placed = false;         // its event is in the history (the IMU has reached t_s)
  std::uint64_t event_id = 0;  // ... that event
  Clock::time_point fed;
  cv::Mat image;
};

struct Job {
  std::int64_t frame_id = -1;
  std::uint64_t event_id = 0;
  double t_s = 0.0;
  Clock::time_point fed;
  geo::RelativePose predicted;
  geo::Mat6 prior = geo::Mat6::Zero();
  cv::Mat image;
};

}  // namespace detail

// The navigator's files name these unqualified, as when they were one file's.
using detail::Clock;
using detail::Event;
using detail::ImuEntry;
using detail::Job;
using detail::kNaN;
using detail::kTimeTolerance_s;
using detail::SnapshotEntry;
using detail::WaitingFrame;

struct RelativeNavigator::Impl {
  Impl(NavigatorConfig c, const filter::NominalState& x0, const filter::Mat24& P0)
      : config(std::move(c)),
        filter(config.filter, x0, P0),
        scratch(config.filter, x0, P0),
        query(config.filter, x0, P0),
        P0_widen(P0),
        protection(config.protection, config.filter.integrity.gate_nis),
        monitor(config.filter.integrity),
        frames(config.filter.integrity.repeated_frame_window_s) {}

  NavigatorConfig config;
  filter::RelativeNavFilter filter;   // the live estimate
  filter::RelativeNavFilter scratch;  // reconstructions for delayed priors
  // solution(kNow): the covariance step to the present is taken on this copy, never on the
  // live filter, so that a query cannot change later estimates (a step taken early splits the
  // filter period and so changes the arithmetic of every step after it).
  filter::RelativeNavFilter query;
  filter::RelativeNavFilter::Snapshot query_snapshot;
  filter::Mat24 P0_widen;  // what a re-initialisation adds to P: the initial covariance
  filter::ProtectionModel protection;
  Phase phase = Phase::kPrecontact;
  filter::IntegrityMonitor monitor;
  filter::IntegrityMonitor scratch_monitor;
  vision::FrameHistory frames;
  Health health;
  double nominal_dt_s = 0.01;
  double t0_s = 0.0;

  // History.
  detail::BoundedDeque<ImuEntry> imu;
  detail::BoundedDeque<SnapshotEntry> snapshots;
  detail::BoundedDeque<Event> events;
  std::int64_t seq = 0;  // IMU samples fed (accepted)
  double t_s = 0.0;      // time of the last sample (the initial state's before any)
  std::uint64_t next_event_id = 1;
  std::int64_t next_frame_id = 0;
  std::size_t max_repropagated = 0;
  int delayed = 0;

  // Frames.
  FrameMeasurer* measurer = nullptr;  // kSynchronous
  std::unique_ptr<FrameMeasurer> owned_measurer;
  WaitingFrame waiting;
  bool in_flight = false;
  Job job;  // the frame the worker measures (or measured)

  // The worker (kThread).
  MeasurerFactory factory;
  std::thread worker;
  std::mutex mutex;
  std::condition_variable cv;
  bool stop = false;
  bool job_ready = false;     // the caller handed `job` to the worker
  bool result_ready = false;  // the worker's result is in `result`
  std::atomic<bool> result_flag{false};
  update::UpdateResult result;
  bool worker_up = false;
  std::exception_ptr worker_error;

  std::function<void(const Solution&)> on_solution;
  std::function<void(const FrameReport&)> on_frame;
  std::function<void(std::int64_t, const Solution&)> on_revision;

  // ---- history (navigator_history.cpp) -----------------------------------------------------

  std::size_t events_at(std::int64_t s) const;
  void take_snapshot(std::size_t events_in);
  void drop_oldest_snapshot();
  void trim_to_snapshots();
  void trim_by_age();
  std::int64_t seq_at(double t) const;
  // Whether an instant is before what the history can return to.
  bool too_old(double t) const { return t < snapshots.front().t_s - kTimeTolerance_s; }
  std::size_t event_index(std::uint64_t id) const;
  Event& add_event(Event::Kind kind, std::int64_t s, std::size_t* index = nullptr);
  FrameOutcome apply(Event& e, filter::RelativeNavFilter& f, filter::IntegrityMonitor& m,
                     bool report);
  std::size_t restore(filter::RelativeNavFilter& f, filter::IntegrityMonitor& m, std::int64_t s,
                      std::size_t stop);
  void repropagate_from(std::size_t from);

  // ---- evidence against the prior (navigator_evidence.cpp) ----------------------------------

  void try_agreeing_run(std::size_t last);

  // ---- frames and the worker (navigator_frames.cpp) -----------------------------------------

  FrameReport report(std::int64_t id, double t, FrameOutcome o, Clock::time_point fed,
                     const char* reason);
  std::uint64_t place_frame(std::int64_t frame_id, double t);
  void prior_at(std::uint64_t id, geo::RelativePose& predicted, geo::Mat6& prior);
  FrameReport complete(std::uint64_t id, std::int64_t frame_id, double t, Clock::time_point fed,
                       const update::UpdateResult& r);
  void worker_loop();
  std::optional<FrameReport> dispatch();
  void collect(bool wait);
  void place_waiting();

  // ---- solution and health (navigator_solution.cpp) -----------------------------------------

  void refresh_health();
  Solution solution_now(const filter::RelativeNavFilter& f, const filter::IntegrityMonitor& m);
  Solution make_solution(const filter::RelativeNavFilter& f,
                         const filter::IntegrityMonitor& m) const;
};

}  // namespace prenav::nav
