// RelativeNavigator's history: restore points of the live filter, the events applied after
// each IMU sample, and the live timeline restored and re-propagated from any of them.
#include "navigator_impl.hpp"
#include <algorithm>
#include <cstddef>
#include <cstdint>

namespace prenav::nav {

// ---- history ------------------------------------------------------------------------

std::size_t RelativeNavigator::Impl::events_at(std::int64_t s) const {
  std::size_t n = 0;
  for (std::size_t i = events.size(); i-- > 0 && events[i].seq >= s;) n += events[i].seq == s;
  return n;
}

// A restore point of the live filter at the present, with the first `events_in` events at
// the present already in it.
void RelativeNavigator::Impl::take_snapshot(std::size_t events_in) {
  if (snapshots.full()) drop_oldest_snapshot();
  SnapshotEntry& e = snapshots.emplace_back();
  e.seq = seq;
  e.t_s = t_s;
  e.events_in = events_in;
  filter.snapshot(e.filter);
  e.monitor = monitor;
}

// The history forgets its oldest restore point and what only it could reach.
void RelativeNavigator::Impl::drop_oldest_snapshot() {
  snapshots.pop_front();
  trim_to_snapshots();
}

void RelativeNavigator::Impl::trim_to_snapshots() {
  if (snapshots.empty()) return;
  const std::int64_t s0 = snapshots.front().seq;
  // Samples up to s0 and events before s0 are behind every restore point.
  while (!imu.empty() && imu.front().seq <= s0) imu.pop_front();
  while (!events.empty() && events.front().seq < s0) events.pop_front();
}

// Keep history_s seconds of restore points (the newest at or before the horizon stays).
void RelativeNavigator::Impl::trim_by_age() {
  const double horizon = t_s - config.history_s;
  while (snapshots.size() > 1 && snapshots[1].t_s <= horizon) drop_oldest_snapshot();
}

// The seq of the last sample at or before t (t at or after the oldest restore point).
std::int64_t RelativeNavigator::Impl::seq_at(double t) const {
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

std::size_t RelativeNavigator::Impl::event_index(std::uint64_t id) const {
  for (std::size_t i = events.size(); i-- > 0;) {
    if (events[i].id == id) return i;
  }
  return events.size();
}

Event& RelativeNavigator::Impl::add_event(Event::Kind kind, std::int64_t s, std::size_t* index) {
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
FrameOutcome RelativeNavigator::Impl::apply(Event& e, filter::RelativeNavFilter& f,
                                            filter::IntegrityMonitor& m, bool report) {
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
std::size_t RelativeNavigator::Impl::restore(filter::RelativeNavFilter& f,
                                             filter::IntegrityMonitor& m, std::int64_t s,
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
void RelativeNavigator::Impl::repropagate_from(std::size_t from) {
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

}  // namespace prenav::nav
