#pragma once
// What became of one camera frame (or pose measurement): the one outcome type of the
// navigator, the simulator's run log and summary.json, whose names it keeps ("ok" for an
// accepted update, "gated" for one the NIS gate refused, the image update's status names for
// frames that gave no measurement).
#include <prenav/filter/health.hpp>
#include <prenav/io/enum_names.hpp>
#include <prenav/update/image_update.hpp>

#include <cstdint>
#include <optional>
#include <ostream>

namespace prenav::nav {

enum class FrameOutcome : std::uint8_t {
  kNone,             // no frame at this epoch (a log row without a sensor epoch)
  kAccepted,         // measured, passed the NIS gate, applied
  kGated,            // measured, refused by the NIS gate (or S not positive definite)
  kRepeatedFrame,    // bit-identical to a recent frame: a stuck buffer (vision/frame_history.hpp)
  kOccluded,         // the search's best render leaves part of the frame unexplained
  kNoTarget,         // featureless frame, or no tanker where predicted
  kAllTilesEmpty,    // the tanker lies outside every rendered tile at the prediction
  kLostTarget,       // the search walked the tanker out of the view
  kIterationCap,     // the search did not converge
  kCovarianceNotPd,  // the prior covariance has no Cholesky factor
  kUnobservable,     // the final information matrix is singular
  kInvalidFrame,     // empty, or a size the renderers do not draw
  kDropout,          // no frame was delivered (the simulator's image dropout)
  kBadImage,         // the frame's file could not be read (a dataset replay)
  kPending,          // handed to the image-update worker, result not in yet
  kDroppedBusy,      // refused by the frame policy: the worker was busy (FramePolicy)
  kTooOld,           // captured before the oldest instant the navigator can return to
  kTooLate,          // measured, but its capture time left the history before the result came
  kPartsDisagree,    // the airframe's parts gave fits that disagree (the image update's
                     // part separation) and excluding one did not resolve it
};

inline constexpr io::EnumName<FrameOutcome> kFrameOutcomeNames[] = {
    {FrameOutcome::kNone, "none"},
    {FrameOutcome::kAccepted, "ok"},
    {FrameOutcome::kGated, "gated"},
    {FrameOutcome::kRepeatedFrame, "repeated_frame"},
    {FrameOutcome::kOccluded, "occluded"},
    {FrameOutcome::kNoTarget, "no_target"},
    {FrameOutcome::kAllTilesEmpty, "all_tiles_empty"},
    {FrameOutcome::kLostTarget, "lost_target"},
    {FrameOutcome::kIterationCap, "iteration_cap"},
    {FrameOutcome::kCovarianceNotPd, "covariance_not_pd"},
    {FrameOutcome::kUnobservable, "unobservable"},
    {FrameOutcome::kInvalidFrame, "invalid_frame"},
    {FrameOutcome::kDropout, "dropout"},
    {FrameOutcome::kBadImage, "bad_image"},
    {FrameOutcome::kPending, "pending"},
    {FrameOutcome::kDroppedBusy, "dropped_busy"},
    {FrameOutcome::kTooOld, "too_old"},
    {FrameOutcome::kTooLate, "too_late"},
    {FrameOutcome::kPartsDisagree, "parts_disagree"},
};

inline const char* outcome_name(FrameOutcome o) { return io::name_of(kFrameOutcomeNames, o); }
inline std::ostream& operator<<(std::ostream& os, FrameOutcome o) { return os << outcome_name(o); }

/// The outcome of an image update that produced no measurement (kOk -> kAccepted is the
/// caller's to decide: a measurement still faces the NIS gate).
FrameOutcome outcome_of(update::UpdateStatus status);

/// How the summary counts an outcome.
enum class OutcomeClass : std::uint8_t {
  kNone,          // no frame: kNone, kPending
  kAccepted,      // kAccepted
  kGated,         // refused by an integrity check: kGated, kOccluded, kRepeatedFrame,
                  // kPartsDisagree
  kNoTarget,      // the frame shows no tanker: kNoTarget, kAllTilesEmpty, kInvalidFrame
  kSearchFailed,  // the search gave no measurement, or it could not be applied in time
  kDropout,       // nothing delivered: kDropout
};
OutcomeClass outcome_class(FrameOutcome o);

/// The integrity monitor's class of a frame the image update judged (filter/health.hpp), which
/// drives its re-acquisition policy: kGated for a frame an integrity check refused, kNoTarget
/// for one without a tanker, kSearchFailed for a search without a result. None for the frames
/// nobody judged - not delivered, unreadable, dropped by the frame policy, too old or too late -
/// which must not count as the tracker losing the tanker; and none for kAccepted and kGated,
/// which the monitor's gate records itself.
std::optional<filter::UpdateHealth> monitor_class(FrameOutcome o);

}  // namespace prenav::nav
