// RelativeNavigator's evidence against the prior: a run of gated frames that agree with
// each other re-initialises the filter (IntegrityConfig::agree_frames).
#include "navigator_impl.hpp"
#include <cstddef>
#include <cstdint>

namespace prenav::nav {

// ---- evidence against the prior (IntegrityConfig::agree_frames) -------------------------

// events[last] is a frame just gated. If it ends a run of agree_frames consecutive measured
// frames all gated, try the run from its first frame with the prior widened by P0 on the
// scratch filter; if every frame of it passes there, re-propagate the live timeline so.
void RelativeNavigator::Impl::try_agreeing_run(std::size_t last) {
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

}  // namespace prenav::nav
