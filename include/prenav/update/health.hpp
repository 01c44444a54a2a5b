#pragma once
// The integrity class (filter/health.hpp) of an image update that produced no measurement,
// for the monitor's counts and its re-acquisition policy.
#include <prenav/filter/health.hpp>
#include <prenav/update/image_update.hpp>

namespace prenav::update {

/// kNoTarget for a frame without a tanker in it (empty, featureless, outside the view);
/// kGated for a result the occlusion check refused (a measurement was found and refused);
/// kSearchFailed for the rest. kOk has no class: it is gated by the filter's NIS.
filter::UpdateHealth health_of(UpdateStatus status);

}  // namespace prenav::update
