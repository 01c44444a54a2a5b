#include <prenav/update/health.hpp>

namespace prenav::update {

filter::UpdateHealth health_of(UpdateStatus status) {
  switch (status) {
    case UpdateStatus::kInvalidFrame:
    case UpdateStatus::kNoTarget:
    case UpdateStatus::kAllTilesEmpty:
      return filter::UpdateHealth::kNoTarget;
    case UpdateStatus::kOccluded:
      return filter::UpdateHealth::kGated;
    case UpdateStatus::kOk:  // (never asked: an accepted search is gated on its NIS)
    case UpdateStatus::kLostTarget:
    case UpdateStatus::kIterationCap:
    case UpdateStatus::kCovarianceNotPd:
    case UpdateStatus::kUnobservable:
      break;
  }
  return filter::UpdateHealth::kSearchFailed;
}

}  // namespace prenav::update
