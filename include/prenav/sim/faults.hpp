#pragma once
// Fault injection for the Monte Carlo simulator (issue 8.3): corrupted camera frames, image and
// IMU dropouts. Large initial errors are the scenario's initial_error mapping.
//
//   faults:                       # optional mapping of a scenario; every sub-mapping optional
//     start_s: 10                 # random frame faults only from this time on (default 0)
//     blank:                      # the frame is replaced by a uniform one (sensor fault)
//       probability: 0.1
//       level: 0                  # its 8-bit level (default 0)
//     occlusion:                  # part of the frame is covered
//       probability: 0.1
//       kind: glare               # glare: a saturated disc with a soft edge (sun glint)
//                                 # boom: a bar from the top edge across the view
//       size_px: 60               # glare radius / boom width (default 60 / 30)
//       level: 255                # its 8-bit level (default 255 glare, 40 boom)
//     stale:                      # the frame is one captured age_s earlier (a stuck buffer)
//       probability: 0.1
//       age_s: 3
//     image_dropout:              # no frames in [start_s, start_s + duration_s)
//       start_s: 20
//       duration_s: 10
//     imu_dropout:                # no IMU samples in the window: the filter holds the last
//       start_s: 30               # good sample's rates across it (as a replay would)
//       duration_s: 1
//
// One uniform draw per frame (from the run's own fault stream) picks at most one random fault,
// so the fault sequence of a run is a function of the run seed alone.
#include <prenav/eval/run_log.hpp>

#include <opencv2/core.hpp>

#include <random>
#include <string>

namespace prenav::io {
class ConfigNode;
}

namespace prenav::sim {

using eval::corrupted;
using eval::fault_name;
using eval::FrameFault;
/// The fault named `name` (as fault_name writes it); std::invalid_argument otherwise.
FrameFault fault_from_name(const std::string& name);

/// A time window [start_s, start_s + duration_s) relative to the scenario's start.
struct TimeWindow {
  double start_s = 0.0;
  double duration_s = 0.0;  // 0: no window
  bool contains(double t_rel_s) const {
    return duration_s > 0.0 && t_rel_s >= start_s && t_rel_s < start_s + duration_s;
  }
  double end_s() const { return start_s + duration_s; }
};

struct FaultConfig {
  double start_s = 0.0;
  double blank_probability = 0.0;
  double blank_level = 0.0;
  enum class Occluder { kGlare, kBoom };
  double occlusion_probability = 0.0;
  Occluder occluder = Occluder::kGlare;
  double occlusion_size_px = 60.0;
  double occlusion_level = 255.0;
  double stale_probability = 0.0;
  double stale_age_s = 3.0;
  TimeWindow image_dropout;
  TimeWindow imu_dropout;

  bool any() const {
    return blank_probability > 0.0 || occlusion_probability > 0.0 || stale_probability > 0.0 ||
           image_dropout.duration_s > 0.0 || imu_dropout.duration_s > 0.0;
  }
};

inline constexpr io::EnumName<FaultConfig::Occluder> kOccluderNames[] = {
    {FaultConfig::Occluder::kGlare, "glare"}, {FaultConfig::Occluder::kBoom, "boom"}};

/// Read a `faults` mapping (see above); ConfigError for every invalid value. `duration_s`
/// is the scenario's: windows must start inside it.
FaultConfig read_fault_config(const io::ConfigNode& node, double duration_s);

/// The fault of a frame at scenario time t_rel_s: a dropout inside its window, else one draw
/// from `rng` (made for every frame, so later frames do not depend on the window) against the
/// probabilities, random faults only from start_s on.
FrameFault draw_frame_fault(const FaultConfig& c, double t_rel_s, std::mt19937_64& rng);

/// Corruptions of an 8-bit single-channel frame (in place).
void blank_frame(cv::Mat& frame, double level);
/// A saturated disc of radius r (px) at `centre` whose edge falls off over r/4.
void glare_blob(cv::Mat& frame, cv::Point2d centre, double radius_px, double level);
/// A bar of width w (px) from `top` (on the top edge) to `bottom` (outside or on the bottom).
void boom_bar(cv::Mat& frame, cv::Point2d top, cv::Point2d bottom, double width_px, double level);
/// The occlusion of the configuration, placed at random over the middle of the frame.
void occlude(cv::Mat& frame, const FaultConfig& c, std::mt19937_64& rng);

}  // namespace prenav::sim
