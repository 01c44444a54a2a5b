#include <prenav/nav/outcome.hpp>

namespace prenav::nav {

FrameOutcome outcome_of(update::UpdateStatus status) {
  switch (status) {
    case update::UpdateStatus::kOk:
      return FrameOutcome::kAccepted;
    case update::UpdateStatus::kInvalidFrame:
      return FrameOutcome::kInvalidFrame;
    case update::UpdateStatus::kNoTarget:
      return FrameOutcome::kNoTarget;
    case update::UpdateStatus::kAllTilesEmpty:
      return FrameOutcome::kAllTilesEmpty;
    case update::UpdateStatus::kLostTarget:
      return FrameOutcome::kLostTarget;
    case update::UpdateStatus::kIterationCap:
      return FrameOutcome::kIterationCap;
    case update::UpdateStatus::kCovarianceNotPd:
      return FrameOutcome::kCovarianceNotPd;
    case update::UpdateStatus::kUnobservable:
      return FrameOutcome::kUnobservable;
    case update::UpdateStatus::kOccluded:
      return FrameOutcome::kOccluded;
    case update::UpdateStatus::kPartsDisagree:
      return FrameOutcome::kPartsDisagree;
  }
  return FrameOutcome::kIterationCap;
}

OutcomeClass outcome_class(FrameOutcome o) {
  switch (o) {
    case FrameOutcome::kNone:
    case FrameOutcome::kPending:
      return OutcomeClass::kNone;
    case FrameOutcome::kAccepted:
      return OutcomeClass::kAccepted;
    case FrameOutcome::kGated:
    case FrameOutcome::kOccluded:
    case FrameOutcome::kRepeatedFrame:
    case FrameOutcome::kPartsDisagree:
      return OutcomeClass::kGated;
    case FrameOutcome::kNoTarget:
    case FrameOutcome::kAllTilesEmpty:
    case FrameOutcome::kInvalidFrame:
      return OutcomeClass::kNoTarget;
    case FrameOutcome::kDropout:
      return OutcomeClass::kDropout;
    case FrameOutcome::kLostTarget:
    case FrameOutcome::kIterationCap:
    case FrameOutcome::kCovarianceNotPd:
    case FrameOutcome::kUnobservable:
    case FrameOutcome::kBadImage:
    case FrameOutcome::kDroppedBusy:
    case FrameOutcome::kTooOld:
    case FrameOutcome::kTooLate:
      break;
  }
  return OutcomeClass::kSearchFailed;
}

std::optional<filter::UpdateHealth> monitor_class(FrameOutcome o) {
  switch (o) {
    case FrameOutcome::kRepeatedFrame:
    case FrameOutcome::kOccluded:
    case FrameOutcome::kPartsDisagree:
      return filter::UpdateHealth::kGated;
    case FrameOutcome::kNoTarget:
    case FrameOutcome::kAllTilesEmpty:
    case FrameOutcome::kInvalidFrame:
      return filter::UpdateHealth::kNoTarget;
    case FrameOutcome::kLostTarget:
    case FrameOutcome::kIterationCap:
    case FrameOutcome::kCovarianceNotPd:
    case FrameOutcome::kUnobservable:
      return filter::UpdateHealth::kSearchFailed;
    case FrameOutcome::kNone:
    case FrameOutcome::kAccepted:
    case FrameOutcome::kGated:
    case FrameOutcome::kDropout:
    case FrameOutcome::kBadImage:
    case FrameOutcome::kPending:
    case FrameOutcome::kDroppedBusy:
    case FrameOutcome::kTooOld:
    case FrameOutcome::kTooLate:
      break;
  }
  return std::nullopt;
}

}  // namespace prenav::nav
