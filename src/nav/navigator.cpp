#include <prenav/nav/navigator.hpp>
#include <prenav/render/model.hpp>
#include <prenav/update/pose_renderer.hpp>
#include <prenav/vision/frame_history.hpp>
#include <prenav/vision/undistort.hpp>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "bounded_deque.hpp"
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <limits>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>

namespace prenav::nav {

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// A frame is applied after the last IMU sample at or before its capture time, to within this.
constexpr double kTimeTolerance_s = 1e-9;

// The renderer configuration with the geometry outputs the search needs.
render::RendererConfig renderer_for(const ImageConfig& c) {
  render::RendererConfig r = c.renderer;
  r.geometry_outputs = r.geometry_outputs || c.update.needs_geometry();
  return r;
}

class ImageMeasurer final : public FrameMeasurer {
 public:
  ImageMeasurer(const ImageConfig& c, const render::Mesh& mesh)
      : pyramid_(renderer_for(c), mesh, c.update.required_downscales()),
        updater_(c.update, pyramid_.levels()),
        undistort_(c.renderer.camera) {}
  update::UpdateResult measure(const geo::RelativePose& predicted, const geo::Mat6& prior,
                               const cv::Mat& frame, double t_s) override {
    return updater_.update(predicted, prior, undistort_.apply(frame), t_s);
  }

 private:
  update::RendererPyramid pyramid_;
  update::ImageUpdater updater_;
  vision::Undistorter undistort_;
};

}  // namespace

std::unique_ptr<FrameMeasurer> make_image_measurer(
    const ImageConfig& config, const std::shared_ptr<const render::Mesh>& mesh) {
  if (mesh) return std::make_unique<ImageMeasurer>(config, *mesh);
  const render::Mesh loaded = render::load_model(config.model_path);
  return std::make_unique<ImageMeasurer>(config, loaded);
}

MeasurerFactory image_measurer_factory(const ImageConfig& config) {
  auto mesh = std::make_shared<const render::Mesh>(render::load_model(config.model_path));
  return [config, mesh]() -> std::unique_ptr<FrameMeasurer> {
    return make_image_measurer(config, mesh);
  };
}

// ---- the implementation ---------------------------------------------------------------------

namespace {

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

}  // namespace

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

  // ---- history ------------------------------------------------------------------------

  std::size_t events_at(std::int64_t s) const {
    std::size_t n = 0;
    for (std::size_t i = events.size(); i-- > 0 && events[i].seq >= s;) n += events[i].seq == s;
    return n;
  }

  // A restore point of the live filter at the present, with the first `events_in` events at
  // the present already in it.
  void take_snapshot(std::size_t events_in) {
    if (snapshots.full()) drop_oldest_snapshot();
    SnapshotEntry& e = snapshots.emplace_back();
    e.seq = seq;
    e.t_s = t_s;
    e.events_in = events_in;
    filter.snapshot(e.filter);
    e.monitor = monitor;
  }

  // The history forgets its oldest restore point and what only it could reach.
  void drop_oldest_snapshot() {
    snapshots.pop_front();
    trim_to_snapshots();
  }

  void trim_to_snapshots() {
    if (snapshots.empty()) return;
    const std::int64_t s0 = snapshots.front().seq;
    // Samples up to s0 and events before s0 are behind every restore point.
    while (!imu.empty() && imu.front().seq <= s0) imu.pop_front();
    while (!events.empty() && events.front().seq < s0) events.pop_front();
  }

  // Keep history_s seconds of restore points (the newest at or before the horizon stays).
  void trim_by_age() {
    const double horizon = t_s - config.history_s;
    while (snapshots.size() > 1 && snapshots[1].t_s <= horizon) drop_oldest_snapshot();
  }

  // The seq of the last sample at or before t (t at or after the oldest restore point).
  std::int64_t seq_at(double t) const {
    if (t >= t_s - kTimeTolerance_s) return seq;
    std::size_t lo = 0, hi = imu.size();  // the first kept sample after t
    while (lo < hi) {
      const std::size_t mid = (lo + hi) / 2;
      if (imu[mid].sample.t_s <= t + kTimeTolerance_s) {
        lo = mid + 1;
      } else {
        hi = mid;
      }
    }
    if (lo == 0) return snapshots.front().seq;
    return imu[lo - 1].seq;
  }

  // Whether an instant is before what the history can return to.
  bool too_old(double t) const { return t < snapshots.front().t_s - kTimeTolerance_s; }

  std::size_t event_index(std::uint64_t id) const {
    for (std::size_t i = events.size(); i-- > 0;) {
      if (events[i].id == id) return i;
    }
    return events.size();
  }

  Event& add_event(Event::Kind kind, std::int64_t s, std::size_t* index = nullptr) {
    if (events.full()) {
      // The oldest event leaves, and the restore points before it (they would need it); the
      // history re-anchors at the present if none is left.
      const std::int64_t e0 = events.front().seq;
      events.pop_front();
      while (!snapshots.empty() && snapshots.front().seq <= e0) snapshots.pop_front();
      if (snapshots.empty()) {
        events.clear();
        imu.clear();
        take_snapshot(0);
        s = seq;
      }
      trim_to_snapshots();
    }
    std::size_t i = events.size();  // after every event at or before s
    while (i > 0 && events[i - 1].seq > s) --i;
    Event& e = events.insert(i);
    e = Event{};
    e.kind = kind;
    e.id = next_event_id++;
    e.seq = s;
    if (index != nullptr) *index = i;
    return e;
  }

  // ---- applying events ------------------------------------------------------------------

  // Apply event e to (f, m). `report` (the live timeline during a re-propagation) reports
  // revised marks and revised frame outcomes and keeps the measurement's NIS; without it the
  // event is left as it is (a reconstruction, or a trial of agree_frames). Returns the
  // measurement's outcome (kPending: e applied none).
  FrameOutcome apply(Event& e, filter::RelativeNavFilter& f, filter::IntegrityMonitor& m,
                     bool report) {
    switch (e.kind) {
      case Event::kMark:
        if (report && on_revision) on_revision(e.tag, solution_now(f, m));
        return FrameOutcome::kPending;
      case Event::kRecord:
        m.record(e.record);
        return FrameOutcome::kPending;
      case Event::kFrame:
      case Event::kPose:
        break;
    }
    f.propagate_covariance();
    if (e.kind == Event::kFrame && !e.filled) return FrameOutcome::kPending;
    if (e.has_record) {
      m.record(e.record);
      return FrameOutcome::kPending;
    }
    if (!e.has_z) return FrameOutcome::kPending;
    filter::UpdateResult u;
    const filter::UpdateHealth h =
        e.reinit ? m.reinitialise(f, e.z, P0_widen, &u) : m.update(f, e.z, &u);
    const bool accepted = h == filter::UpdateHealth::kAccepted;
    const FrameOutcome o = accepted ? FrameOutcome::kAccepted : FrameOutcome::kGated;
    if (!report && e.reported != FrameOutcome::kPending) return o;
    e.nis = u.nis;
    if (e.reported == FrameOutcome::kPending) {
      e.reported = o;
    } else if (o != e.reported && report) {
      e.reported = o;
      ++health.revised_outcomes;
      if (on_frame && e.kind == Event::kFrame) {
        FrameReport r;
        r.frame_id = e.tag;
        r.capture_t_s = e.t_s;
        r.outcome = o;
        r.revised = true;
        r.nis = u.nis;
        r.measured = true;
        r.measurement = e.z;
        on_frame(r);
      }
    }
    return o;
  }

  // Restore (f, m) to the state just before events[stop] - every event at seq s before it
  // applied - from the last restore point at or before it. Returns the samples replayed.
  std::size_t restore(filter::RelativeNavFilter& f, filter::IntegrityMonitor& m, std::int64_t s,
                      std::size_t stop) {
    std::size_t k = snapshots.size();
    std::size_t rank = 0;  // events at s before stop
    for (std::size_t i = stop; i-- > 0 && events[i].seq == s;) ++rank;
    while (k > 1 && (snapshots[k - 1].seq > s ||
                     (snapshots[k - 1].seq == s && snapshots[k - 1].events_in > rank))) {
      --k;
    }
    const SnapshotEntry& snap = snapshots[k - 1];
    f.restore(snap.filter);
    m = snap.monitor;
    std::size_t ev = 0;
    while (ev < events.size() && events[ev].seq < snap.seq) ++ev;
    ev += snap.events_in;
    std::size_t replayed = 0;
    for (std::int64_t at = snap.seq;; ++at) {
      if (at > snap.seq) {
        f.propagate(imu[static_cast<std::size_t>(at - imu.front().seq)].sample);
        ++replayed;
      }
      while (ev < stop && events[ev].seq == at) apply(events[ev++], f, m, false);
      if (at >= s) break;
    }
    return replayed;
  }

  // The live timeline again from events[from] on: restored to just before it, then every
  // event and sample after it, with fresh restore points.
  void repropagate_from(std::size_t from) {
    const std::int64_t s = events[from].seq;
    std::size_t rank = 0;
    for (std::size_t i = from; i-- > 0 && events[i].seq == s;) ++rank;
    restore(filter, monitor, s, from);
    // Restore points after it were made without the change.
    std::size_t keep = snapshots.size();
    while (keep > 1 && (snapshots[keep - 1].seq > s ||
                        (snapshots[keep - 1].seq == s && snapshots[keep - 1].events_in > rank))) {
      --keep;
    }
    snapshots.truncate(keep);
    std::size_t replayed = 0;
    std::size_t ev = from;
    const std::int64_t now = seq;
    const double t_now = t_s;
    for (std::int64_t at = s;; ++at) {
      if (at > s) {
        const ins::ImuSample& sample = imu[static_cast<std::size_t>(at - imu.front().seq)].sample;
        filter.propagate(sample);
        ++replayed;
        if (filter.covariance_time_s() == filter.nominal().wing.t_s) {
          seq = at;  // (take_snapshot stamps the present)
          t_s = sample.t_s;
          if (!snapshots.full()) take_snapshot(0);
          seq = now;
          t_s = t_now;
        }
      }
      while (ev < events.size() && events[ev].seq == at) apply(events[ev++], filter, monitor, true);
      if (at >= now) break;
    }
    max_repropagated = std::max(max_repropagated, replayed);
  }

  // ---- evidence against the prior (IntegrityConfig::agree_frames) -------------------------

  // events[last] is a frame just gated. If it ends a run of agree_frames consecutive measured
  // frames all gated, try the run from its first frame with the prior widened by P0 on the
  // scratch filter; if every frame of it passes there, re-propagate the live timeline so.
  void try_agreeing_run(std::size_t last) {
    const int n = config.filter.integrity.agree_frames;
    if (n < 2) return;
    std::size_t first = last;
    int count = 0;
    for (std::size_t i = last + 1; i-- > 0 && count < n;) {
      const Event& e = events[i];
      if (e.kind != Event::kFrame || !e.has_z) continue;  // marks, refused searches, pending
      if (e.reported != FrameOutcome::kGated) return;
      first = i;
      ++count;
    }
    if (count < n || events[first].reinit || events[first].reinit_tried) return;

    const std::int64_t s = events[first].seq;
    restore(scratch, scratch_monitor, s, first);
    events[first].reinit = true;
    bool agree = true;
    std::size_t ev = first;
    for (std::int64_t at = s; agree; ++at) {
      if (at > s) scratch.propagate(imu[static_cast<std::size_t>(at - imu.front().seq)].sample);
      while (agree && ev < events.size() && events[ev].seq == at) {
        Event& e = events[ev++];
        const FrameOutcome o = apply(e, scratch, scratch_monitor, false);
        if (e.kind == Event::kFrame && e.has_z) agree = o == FrameOutcome::kAccepted;
      }
      if (at >= seq) break;
    }
    if (!agree) {
      events[first].reinit = false;
      events[first].reinit_tried = true;
      return;
    }
    // The last frame's report is still to be made (complete() makes it): not a revision.
    events[last].reported = FrameOutcome::kPending;
    repropagate_from(first);
  }

  // ---- frames -----------------------------------------------------------------------------

  FrameReport report(std::int64_t id, double t, FrameOutcome o, Clock::time_point fed,
                     const char* reason) {
    FrameReport r;
    r.frame_id = id;
    r.capture_t_s = t;
    r.outcome = o;
    r.nis = kNaN;
    r.reason = reason;
    r.latency_s = std::chrono::duration<double>(Clock::now() - fed).count();
    if (o != FrameOutcome::kPending) {
      health.last_outcome = o;
      health.last_frame_t_s = t;
      refresh_health();
      if (on_frame) on_frame(r);
    }
    return r;
  }

  // The event of a frame at its capture time; the live filter takes the event's covariance
  // step at once at the present, else by re-propagation.
  std::uint64_t place_frame(std::int64_t frame_id, double t) {
    std::size_t index = 0;
    Event& e = add_event(Event::kFrame, seq_at(t), &index);
    e.tag = frame_id;
    e.t_s = t;
    const std::uint64_t id = e.id;
    if (index + 1 == events.size() && e.seq == seq) {
      filter.propagate_covariance();
    } else {
      repropagate_from(index);
    }
    return id;
  }

  // The predicted pose and prior at event `id`: the state just before it, then its step.
  void prior_at(std::uint64_t id, geo::RelativePose& predicted, geo::Mat6& prior) {
    const std::size_t i = event_index(id);
    const bool at_end = i + 1 == events.size() && events[i].seq == seq;
    filter::RelativeNavFilter& f = at_end ? filter : scratch;
    filter::IntegrityMonitor& m = at_end ? monitor : scratch_monitor;
    if (!at_end) {
      restore(scratch, scratch_monitor, events[i].seq, i);
      scratch.propagate_covariance();
    }
    predicted = f.predicted_measurement();
    prior = f.measurement_covariance_prior() * m.prior_inflation();
  }

  // A frame's result is in: fill its event and apply it (re-propagating when it is not the
  // last thing that happened).
  FrameReport complete(std::uint64_t id, std::int64_t frame_id, double t, Clock::time_point fed,
                       const update::UpdateResult& r) {
    FrameReport rep;
    rep.frame_id = frame_id;
    rep.capture_t_s = t;
    rep.nis = kNaN;
    rep.search_s = r.latency_s;
    rep.correlation = r.correlation;
    rep.unexplained_fraction = r.unexplained_fraction;
    rep.tiles_rendered = r.tiles_rendered;
    rep.reason = r.reason.c_str();
    const std::size_t i = event_index(id);
    if (i == events.size()) {
      ++health.results_too_late;
      rep.outcome = FrameOutcome::kTooLate;
      rep.reason = "the frame's capture time left the navigator's history before its result";
    } else {
      Event& e = events[i];
      e.filled = true;
      if (r.ok()) {
        e.has_z = true;
        e.z = r.measurement;
        e.z.R.diagonal() += config.image.extra_R_sigma.cwiseAbs2();
        rep.measured = true;
        rep.measurement = e.z;
      } else {
        rep.outcome = outcome_of(r.status);
        if (const auto h = monitor_class(rep.outcome)) {
          e.has_record = true;
          e.record = *h;
        }
        e.reported = rep.outcome;
      }
      if (i + 1 == events.size() && e.seq == seq) {
        // The live filter is right after the event's covariance step: the rest of it.
        if (e.has_record) monitor.record(e.record);
        if (e.has_z) {
          filter::UpdateResult u;
          const bool ok = monitor.update(filter, e.z, &u) == filter::UpdateHealth::kAccepted;
          e.reported = ok ? FrameOutcome::kAccepted : FrameOutcome::kGated;
          e.nis = u.nis;
        }
      } else {
        repropagate_from(i);
        ++delayed;
      }
      const std::size_t k = event_index(id);
      if (events[k].has_z && events[k].reported == FrameOutcome::kGated) try_agreeing_run(k);
      const Event& done = events[event_index(id)];
      if (done.has_z) {
        rep.outcome = done.reported;
        rep.nis = done.nis;
      }
      if (rep.outcome == FrameOutcome::kAccepted) health.last_accepted_t_s = t;
    }
    rep.latency_s = std::chrono::duration<double>(Clock::now() - fed).count();
    health.last_outcome = rep.outcome;
    health.last_frame_t_s = t;
    refresh_health();
    if (on_frame) on_frame(rep);
    return rep;
  }

  // ---- the worker ------------------------------------------------------------------------

  void worker_loop() {
    std::unique_ptr<FrameMeasurer> m;
    try {
      m = factory();
    } catch (...) {
      const std::lock_guard<std::mutex> lock(mutex);
      worker_error = std::current_exception();
      worker_up = true;
      cv.notify_all();
      return;
    }
    {
      const std::lock_guard<std::mutex> lock(mutex);
      worker_up = true;
    }
    cv.notify_all();
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mutex);
        cv.wait(lock, [&] { return stop || job_ready; });
        if (stop) return;
        job_ready = false;
      }
      update::UpdateResult r;
      try {
        r = m->measure(job.predicted, job.prior, job.image, job.t_s);
      } catch (const std::exception& ex) {
        r.status = update::UpdateStatus::kInvalidFrame;
        r.reason = std::string("the image update failed: ") + ex.what();
      }
      {
        const std::lock_guard<std::mutex> lock(mutex);
        result = std::move(r);
        result_ready = true;
        result_flag.store(true, std::memory_order_release);
      }
      cv.notify_all();
    }
  }

  // Measure the waiting frame when the measurer is free and the frame has its place:
  // kSynchronous at once (returns its report), kThread on the worker.
  std::optional<FrameReport> dispatch() {
    if (in_flight || !waiting.used || !waiting.placed) return std::nullopt;
    if (config.mode == WorkerMode::kSynchronous) {
      waiting.used = false;
      geo::RelativePose predicted;
      geo::Mat6 prior;
      prior_at(waiting.event_id, predicted, prior);
      const update::UpdateResult r =
          measurer->measure(predicted, prior, waiting.image, waiting.t_s);
      return complete(waiting.event_id, waiting.frame_id, waiting.t_s, waiting.fed, r);
    }
    job.frame_id = waiting.frame_id;
    job.event_id = waiting.event_id;
    job.t_s = waiting.t_s;
    job.fed = waiting.fed;
    prior_at(job.event_id, job.predicted, job.prior);
    std::swap(job.image, waiting.image);
    waiting.used = false;
    in_flight = true;
    {
      const std::lock_guard<std::mutex> lock(mutex);
      job_ready = true;
    }
    cv.notify_all();
    return std::nullopt;
  }

  // Apply the worker's result if it is in (waiting for it when `wait`).
  void collect(bool wait) {
    if (!in_flight) return;
    if (!wait && !result_flag.load(std::memory_order_acquire)) return;
    update::UpdateResult r;
    {
      std::unique_lock<std::mutex> lock(mutex);
      if (wait) cv.wait(lock, [&] { return result_ready; });
      result_ready = false;
      result_flag.store(false, std::memory_order_relaxed);
      std::swap(r, result);
    }
    in_flight = false;
    complete(job.event_id, job.frame_id, job.t_s, job.fed, r);
    {
      const std::lock_guard<std::mutex> lock(mutex);
      std::swap(r, result);  // the slot keeps its string's storage
    }
    dispatch();
  }

  // A waiting frame whose capture time the IMU has reached gets its place in the history.
  void place_waiting() {
    if (!waiting.used || waiting.placed || waiting.t_s > t_s + kTimeTolerance_s) return;
    if (too_old(waiting.t_s)) {
      waiting.used = false;
      ++health.frames_too_old;
      report(waiting.frame_id, waiting.t_s, FrameOutcome::kTooOld, waiting.fed,
             "captured before the oldest instant the navigator's history keeps");
      return;
    }
    waiting.event_id = place_frame(waiting.frame_id, waiting.t_s);
    waiting.placed = true;
  }

  // ---- solution and health ------------------------------------------------------------------

  void refresh_health() {
    health.counts = monitor.counts();
    health.consecutive_rejections = monitor.consecutive_rejections();
    health.reacquiring = monitor.reacquiring();
    health.reacquisitions = monitor.counts().reacquired + monitor.counts().reinitialised;
    health.covariance_repairs = filter.covariance_repairs();
    health.covariance_finite = filter.covariance_finite();
    const double since = health.last_accepted_t_s < 0.0 ? t_s - t0_s + config.vision_timeout_s
                                                        : t_s - health.last_accepted_t_s;
    health.vision_ok = since <= config.vision_timeout_s;
    health.vision_degraded_s = health.vision_ok ? 0.0 : since - config.vision_timeout_s;
  }

  // The solution of (f, m) with its covariance stepped to f's last sample, f unchanged.
  Solution solution_now(const filter::RelativeNavFilter& f, const filter::IntegrityMonitor& m) {
    f.snapshot(query_snapshot);
    query.restore(query_snapshot);
    query.propagate_covariance();
    return make_solution(query, m);
  }

  Solution make_solution(const filter::RelativeNavFilter& f,
                         const filter::IntegrityMonitor& m) const {
    Solution s;
    const filter::NominalState& x = f.nominal();
    s.t_s = x.wing.t_s;
    s.covariance_t_s = f.covariance_time_s();
    s.relative = f.state();
    s.camera = f.predicted_measurement();
    const filter::Mat6x24 H = f.H();
    s.cov_camera.noalias() = H * f.covariance() * H.transpose();
    s.v_L_L_m_per_s = x.lead.v_L_L;
    s.cov_v_L_L = f.covariance().block<3, 3>(filter::ix::kVelL, filter::ix::kVelL);
    s.v_L_n_m_per_s = s.relative.C_L_n * x.lead.v_L_L;
    s.v_LW_W_m_per_s = filter::relative_velocity_W(x);
    const Eigen::Matrix<double, 3, filter::kStateDim> J = filter::relative_velocity_jacobian_W(x);
    s.cov_v_LW_W.noalias() = J * f.covariance() * J.transpose();
    s.health = health;
    s.health.counts = m.counts();
    // Protection levels: the fault hypotheses' separations mapped to the relative pose in W.
    const filter::Mat6x24 JW = filter::relative_jacobian_W(x);
    std::array<geo::Mat6, filter::RelativeNavFilter::kMaxFaultHypotheses> sep;
    for (int k = 0; k < f.fault_hypotheses(); ++k) {
      const geo::Mat6 G = JW * f.separation_factor(k);
      sep[static_cast<std::size_t>(k)].noalias() = G * G.transpose();
    }
    s.integrity.pl = protection.levels(s.relative.cov_W, sep.data(), f.fault_hypotheses());
    s.integrity.phase = phase;
    s.integrity.alert_limit_m = config.alert_limits.of(phase);
    s.integrity.alert = !s.integrity.pl.finite() || !f.covariance_finite() ||
                        s.integrity.pl.radial_m > s.integrity.alert_limit_m || m.reacquiring();
    return s;
  }
};

// ---- the public face ---------------------------------------------------------------------

namespace {

// The initial state and covariance a navigator can start from: finite, rotations orthonormal
// (to the 1e-6 an attitude read from 8 significant digits keeps), P0 symmetric and positive
// semi-definite (eigenvalues above -1e-12 of the largest: what symmetric round-off leaves).
void check_initial(const filter::NominalState& x0, const filter::Mat24& P0) {
  const auto bad = [](const std::string& what) {
    throw std::invalid_argument("RelativeNavigator: initial state: " + what);
  };
  const ins::NavState& w = x0.wing;
  if (!std::isfinite(w.t_s) || !w.C_b_e.allFinite() || !w.v_eb_e.allFinite() ||
      !w.p_eb_e.allFinite()) {
    bad("the wing's time, attitude, velocity and position must be finite");
  }
  if (!x0.accel_bias_b.allFinite() || !x0.gyro_bias_b.allFinite()) {
    bad("the bias estimates must be finite");
  }
  if (!std::isfinite(x0.lead.t_s) || !x0.lead.p_L_e.allFinite() || !x0.lead.v_L_L.allFinite() ||
      !x0.lead.rpy_rad.allFinite()) {
    bad("the lead's time, position, velocity and attitude must be finite");
  }
  if (!(w.C_b_e * w.C_b_e.transpose() - geo::Mat3::Identity()).isZero(1e-6) ||
      !(w.C_b_e.determinant() > 0.0)) {
    bad("the wing attitude C_b_e is not a rotation matrix (orthonormal, determinant +1)");
  }
  for (int i = 0; i < 24; ++i) {
    for (int j = 0; j < 24; ++j) {
      if (!std::isfinite(P0(i, j))) {
        bad("P0(" + std::to_string(i) + "," + std::to_string(j) + ") is not finite");
      }
    }
  }
  const double scale = P0.cwiseAbs().maxCoeff();
  for (int i = 0; i < 24; ++i) {
    if (P0(i, i) < 0.0) {
      bad("P0(" + std::to_string(i) + "," + std::to_string(i) + ") = " + std::to_string(P0(i, i)) +
          ": a variance cannot be negative");
    }
  }
  if (!(P0 - P0.transpose()).isZero(1e-9 * std::max(scale, 1e-300))) {
    bad("P0 is not symmetric");
  }
  const Eigen::SelfAdjointEigenSolver<filter::Mat24> eig(P0, Eigen::EigenvaluesOnly);
  if (eig.info() != Eigen::Success || eig.eigenvalues().minCoeff() < -1e-12 * scale) {
    bad("P0 is not positive semi-definite (smallest eigenvalue " +
        std::to_string(eig.eigenvalues().minCoeff()) + ")");
  }
}

}  // namespace

RelativeNavigator::RelativeNavigator(NavigatorConfig config, const filter::NominalState& x0,
                                     const filter::Mat24& P0, MeasurerFactory factory,
                                     FrameMeasurer* borrowed) {
  check_initial(x0, P0);
  if (!(config.history_s > 0.0) || !(config.max_frame_rate_hz > 0.0) ||
      !(config.max_gap_intervals >= 1.0) || !(config.vision_timeout_s > 0.0)) {
    throw std::invalid_argument(
        "RelativeNavigator: history_s, max_frame_rate_hz and vision_timeout_s must be > 0 and "
        "max_gap_intervals >= 1");
  }
  if (config.has_image &&
      (config.image.renderer.camera.width <= 0 || config.image.renderer.camera.height <= 0)) {
    throw std::invalid_argument(
        "RelativeNavigator: the image configuration needs a camera (renderer.camera)");
  }
  impl_ = std::make_unique<Impl>(std::move(config), x0, P0);
  Impl& I = *impl_;
  const NavigatorConfig& c = I.config;
  I.nominal_dt_s = c.filter.imu.sample_interval_s;
  I.t_s = x0.wing.t_s;
  I.t0_s = x0.wing.t_s;
  // Sizes: the samples of history_s (and a margin), a restore point per covariance step (the
  // filter takes one every period and at every frame, mark and pose measurement), and the
  // events of history_s at the highest frame rate (a frame and a log mark each).
  const double span = c.history_s * 1.25;
  const auto imu_capacity = static_cast<std::size_t>(std::ceil(span / I.nominal_dt_s)) + 64;
  const auto snap_capacity =
      static_cast<std::size_t>(std::ceil(span * (c.filter.filter_rate_hz + c.max_frame_rate_hz))) +
      16;
  const auto event_capacity = static_cast<std::size_t>(std::ceil(
                                  span * (2.0 * c.max_frame_rate_hz + c.filter.filter_rate_hz))) +
                              64;
  I.imu = detail::BoundedDeque<ImuEntry>(imu_capacity);
  I.snapshots = detail::BoundedDeque<SnapshotEntry>(snap_capacity);
  I.events = detail::BoundedDeque<Event>(event_capacity);
  I.take_snapshot(0);
  I.refresh_health();
  if (!c.has_image) return;

  const cv::Size size(c.image.renderer.camera.width, c.image.renderer.camera.height);
  I.waiting.image.create(size, CV_8UC1);
  I.job.image.create(size, CV_8UC1);
  if (c.mode == WorkerMode::kSynchronous) {
    if (borrowed != nullptr) {
      I.measurer = borrowed;
    } else {
      I.owned_measurer = factory ? factory() : make_image_measurer(c.image);
      I.measurer = I.owned_measurer.get();
    }
    return;
  }
  I.factory = factory ? std::move(factory) : image_measurer_factory(c.image);
  I.worker = std::thread([&I] { I.worker_loop(); });
  std::unique_lock<std::mutex> lock(I.mutex);
  I.cv.wait(lock, [&] { return I.worker_up; });
  if (I.worker_error) {
    lock.unlock();
    I.worker.join();
    std::rethrow_exception(I.worker_error);
  }
}

RelativeNavigator::~RelativeNavigator() {
  if (impl_ && impl_->worker.joinable()) {
    {
      const std::lock_guard<std::mutex> lock(impl_->mutex);
      impl_->stop = true;
    }
    impl_->cv.notify_all();
    impl_->worker.join();
  }
}

ImuStatus RelativeNavigator::feed_imu(const ins::ImuSample& in) noexcept {
  Impl& I = *impl_;
  if (!std::isfinite(in.t_s) || !std::isfinite(in.dt_s) || !(in.dt_s > 0.0) ||
      !in.dtheta_ib_b.allFinite() || !in.dv_ib_b.allFinite()) {
    ++I.health.imu_refused;
    return ImuStatus::kNonFinite;
  }
  if (!(in.t_s > I.t_s + kTimeTolerance_s)) {
    ++I.health.imu_refused;
    return ImuStatus::kOutOfOrder;
  }
  // Increments over more time than passed since the previous sample (beyond half a nominal
  // interval of timestamp jitter) would integrate time twice: dt_s = 1e9 s four ms on.
  if (in.dt_s > (in.t_s - I.t_s) + 0.5 * I.nominal_dt_s) {
    ++I.health.imu_refused;
    return ImuStatus::kBadInterval;
  }
  ImuStatus status = ImuStatus::kOk;
  ins::ImuSample s = in;
  const double gap_s = (in.t_s - in.dt_s) - I.t_s;
  if (gap_s > (I.config.max_gap_intervals - 1.0) * I.nominal_dt_s + kTimeTolerance_s) {
    // Bridged: the sample's rates held across the gap too (as a dataset replay does).
    const double dt = in.t_s - I.t_s;
    s.dtheta_ib_b = in.dtheta_ib_b * (dt / in.dt_s);
    s.dv_ib_b = in.dv_ib_b * (dt / in.dt_s);
    s.dt_s = dt;
    ++I.health.imu_gaps;
    status = ImuStatus::kGap;
  }
  if (I.imu.full()) {
    // The oldest sample leaves, and the restore points that need it; with none left the
    // history re-anchors at the present below.
    const std::int64_t s0 = I.imu.front().seq;
    I.imu.pop_front();
    while (!I.snapshots.empty() && I.snapshots.front().seq < s0) I.snapshots.pop_front();
    I.trim_to_snapshots();
  }
  ++I.seq;
  I.imu.push_back(ImuEntry{I.seq, s});
  I.filter.propagate(s);
  I.t_s = s.t_s;
  if (I.snapshots.empty()) {
    I.events.clear();
    I.take_snapshot(0);
  } else if (I.filter.covariance_time_s() == I.filter.nominal().wing.t_s) {
    I.take_snapshot(0);
  }
  I.trim_by_age();
  I.place_waiting();
  if (I.config.mode == WorkerMode::kThread) I.collect(false);
  I.dispatch();
  I.refresh_health();
  if (I.on_solution) I.on_solution(I.make_solution(I.filter, I.monitor));
  return status;
}

FrameReport RelativeNavigator::feed_frame(double capture_t_s, const cv::Mat& image) noexcept {
  Impl& I = *impl_;
  const auto fed = Clock::now();
  const std::int64_t id = I.next_frame_id++;
  ++I.health.frames_received;
  try {
    if (!I.config.has_image) {
      return I.report(id, capture_t_s, FrameOutcome::kInvalidFrame, fed,
                      "the navigator has no image configuration");
    }
    if (image.empty() || image.cols != I.job.image.cols || image.rows != I.job.image.rows ||
        !std::isfinite(capture_t_s)) {
      return I.report(id, capture_t_s, FrameOutcome::kInvalidFrame, fed,
                      "the frame is empty, of another size than the camera's, or its time is "
                      "not finite");
    }
    if (I.too_old(capture_t_s)) {
      ++I.health.frames_too_old;
      return I.report(id, capture_t_s, FrameOutcome::kTooOld, fed,
                      "captured before the oldest instant the navigator's history keeps");
    }
    if (I.frames.repeated(image, capture_t_s)) {
      // A stuck or replayed buffer: nothing new to measure (vision/frame_history.hpp); a
      // rejection at its capture time.
      std::size_t index = 0;
      Event& e = I.add_event(Event::kRecord, I.seq_at(capture_t_s), &index);
      e.record = filter::UpdateHealth::kGated;
      if (index + 1 == I.events.size() && e.seq == I.seq) {
        I.monitor.record(e.record);
      } else {
        I.repropagate_from(index);
      }
      return I.report(id, capture_t_s, FrameOutcome::kRepeatedFrame, fed,
                      "the frame is bit-identical to a recent one (a stuck or replayed buffer)");
    }
    const bool threaded = I.config.mode == WorkerMode::kThread;
    if (threaded) I.collect(false);
    // The frame policy, while a frame is being measured.
    if (threaded && I.in_flight) {
      const FramePolicy p = I.config.frame_policy;
      if (p == FramePolicy::kDropNewest || (p == FramePolicy::kQueueOne && I.waiting.used)) {
        ++I.health.frames_dropped_busy;
        return I.report(id, capture_t_s, FrameOutcome::kDroppedBusy, fed,
                        "the image update is busy (frame policy)");
      }
      if (I.waiting.used) {  // kDropOldest: the waiting frame gives way to this one
        ++I.health.frames_dropped_busy;
        if (I.waiting.placed) {
          const std::size_t i = I.event_index(I.waiting.event_id);
          if (i < I.events.size()) {
            I.events[i].filled = true;  // no result: only its covariance step stays
            I.events[i].reported = FrameOutcome::kDroppedBusy;
          }
        }
        I.waiting.used = false;
        I.report(I.waiting.frame_id, I.waiting.t_s, FrameOutcome::kDroppedBusy, I.waiting.fed,
                 "replaced by a newer frame while the image update was busy (frame policy)");
      }
    }
    I.waiting.used = true;
    I.waiting.frame_id = id;
    I.waiting.t_s = capture_t_s;
    I.waiting.fed = fed;
    I.waiting.placed = false;
    if (image.type() == CV_8UC1) {
      image.copyTo(I.waiting.image);
    } else {
      vision::to_gray_float(image).copyTo(I.waiting.image);
    }
    I.place_waiting();
    if (const std::optional<FrameReport> done = I.dispatch()) return *done;
    FrameReport pending;
    pending.frame_id = id;
    pending.capture_t_s = capture_t_s;
    pending.outcome =
        I.waiting.used || I.in_flight ? FrameOutcome::kPending : I.health.last_outcome;
    pending.nis = kNaN;
    return pending;
  } catch (const std::exception&) {
    // Only a failed allocation gets here (the frame copy).
    return I.report(id, capture_t_s, FrameOutcome::kInvalidFrame, fed,
                    "the frame could not be copied");
  }
}

FrameReport RelativeNavigator::feed_frame(double capture_t_s, const std::uint8_t* pixels, int width,
                                          int height, std::size_t stride_bytes) noexcept {
  if (pixels == nullptr || width <= 0 || height <= 0 ||
      stride_bytes < static_cast<std::size_t>(width)) {
    return feed_frame(capture_t_s, cv::Mat());
  }
  // A header over the caller's buffer (feed_frame copies it before returning).
  const cv::Mat view(height, width, CV_8UC1, const_cast<std::uint8_t*>(pixels), stride_bytes);
  return feed_frame(capture_t_s, view);
}

FrameReport RelativeNavigator::feed_pose(const geo::RelativePoseMeasurement& z) noexcept {
  Impl& I = *impl_;
  Event& e = I.add_event(Event::kPose, I.seq);
  e.has_z = true;
  e.z = z;
  I.apply(e, I.filter, I.monitor, false);
  FrameReport r;
  r.capture_t_s = I.t_s;
  r.outcome = e.reported;
  r.nis = e.nis;
  r.measured = true;
  r.measurement = z;
  if (r.outcome == FrameOutcome::kAccepted) I.health.last_accepted_t_s = I.t_s;
  I.health.last_outcome = r.outcome;
  I.health.last_frame_t_s = I.t_s;
  I.refresh_health();
  return r;
}

void RelativeNavigator::note_missed_measurement(FrameOutcome why) noexcept {
  Impl& I = *impl_;
  const std::optional<filter::UpdateHealth> h = monitor_class(why);
  if (!h) return;
  Event& e = I.add_event(Event::kRecord, I.seq);
  e.record = *h;
  I.monitor.record(*h);
  I.health.last_outcome = why;
  I.health.last_frame_t_s = I.t_s;
  I.refresh_health();
}

void RelativeNavigator::poll() noexcept {
  if (impl_->config.mode == WorkerMode::kThread) impl_->collect(false);
}

void RelativeNavigator::flush() noexcept {
  Impl& I = *impl_;
  while (I.in_flight) I.collect(true);
  if (I.waiting.used && !I.waiting.placed) {
    I.waiting.used = false;
    ++I.health.results_too_late;
    I.report(I.waiting.frame_id, I.waiting.t_s, FrameOutcome::kTooLate, I.waiting.fed,
             "the IMU never reached the frame's capture time");
  }
  I.refresh_health();
}

int RelativeNavigator::frames_pending() const noexcept {
  return (impl_->in_flight ? 1 : 0) + (impl_->waiting.used ? 1 : 0);
}

Solution RelativeNavigator::solution(CovarianceAt at, std::int64_t mark) noexcept {
  Impl& I = *impl_;
  I.refresh_health();
  if (at != CovarianceAt::kNow) return I.make_solution(I.filter, I.monitor);
  if (mark >= 0) I.add_event(Event::kMark, I.seq).tag = mark;
  return I.solution_now(I.filter, I.monitor);
}

void RelativeNavigator::set_phase(Phase phase) noexcept { impl_->phase = phase; }

void RelativeNavigator::set_solution_callback(std::function<void(const Solution&)> callback) {
  impl_->on_solution = std::move(callback);
}
void RelativeNavigator::set_frame_callback(std::function<void(const FrameReport&)> callback) {
  impl_->on_frame = std::move(callback);
}
void RelativeNavigator::set_revision_callback(
    std::function<void(std::int64_t, const Solution&)> callback) {
  impl_->on_revision = std::move(callback);
}

const NavigatorConfig& RelativeNavigator::config() const { return impl_->config; }
const filter::RelativeNavFilter& RelativeNavigator::filter() const { return impl_->filter; }
const Health& RelativeNavigator::health() const { return impl_->health; }
std::size_t RelativeNavigator::max_repropagated_samples() const { return impl_->max_repropagated; }
int RelativeNavigator::delayed_updates() const { return impl_->delayed; }

}  // namespace prenav::nav
