// RelativeNavigator's frames: their reports, their place in the history, the prior they are
// measured against and their results applied; the worker that measures them (kThread).
#include "navigator_impl.hpp"
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

namespace prenav::nav {

// ---- frames -----------------------------------------------------------------------------

FrameReport RelativeNavigator::Impl::report(std::int64_t id, double t, FrameOutcome o,
                                            Clock::time_point fed, const char* reason) {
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
std::uint64_t RelativeNavigator::Impl::place_frame(std::int64_t frame_id, double t) {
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
void RelativeNavigator::Impl::prior_at(std::uint64_t id, geo::RelativePose& predicted,
                                       geo::Mat6& prior) {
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
FrameReport RelativeNavigator::Impl::complete(std::uint64_t id, std::int64_t frame_id, double t,
                                              Clock::time_point fed,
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

void RelativeNavigator::Impl::worker_loop() {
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
std::optional<FrameReport> RelativeNavigator::Impl::dispatch() {
  if (in_flight || !waiting.used || !waiting.placed) return std::nullopt;
  if (config.mode == WorkerMode::kSynchronous) {
    waiting.used = false;
    geo::RelativePose predicted;
    geo::Mat6 prior;
    prior_at(waiting.event_id, predicted, prior);
    const update::UpdateResult r = measurer->measure(predicted, prior, waiting.image, waiting.t_s);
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
void RelativeNavigator::Impl::collect(bool wait) {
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
void RelativeNavigator::Impl::place_waiting() {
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

}  // namespace prenav::nav
