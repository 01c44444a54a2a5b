#pragma once
// Replay of a recorded (or simulated) dataset (io/dataset.hpp) through the navigator
// (nav/navigator.hpp): its IMU samples and camera frames fed in time order, a row logged
// (eval/run_log.hpp, so the simulator's CSV, summary and plots apply) at every image and every
// ground-truth timestamp.
//
// Offline (the default): the navigator is synchronous - each frame is measured and applied
// before the replay moves on. IMU times are t_ns 1e-9 and each interval comes from consecutive
// timestamps (io::imu_sample_of), so a dataset written by io::DatasetWriter from the very
// samples a simulated run fed its navigator reproduces that run's estimates exactly.
//
// Real time (config.realtime): the IMU is paced at sensor time (times `speed`) and the image
// update runs on the navigator's worker thread while propagation goes on; each measurement is
// applied at its frame's capture time by re-propagation (nav/navigator.hpp). Rows are logged
// when their time comes, with the estimate available then (ReplayResult::available), and
// revised when a delayed measurement from before them comes in (ReplayResult::run). With the
// frame policy queue_one a frame captured while another is measured waits for it, so its
// search starts from the prior the offline replay gives it: once every result is in, the
// revised rows equal the offline replay's, number for number - provided no frame was lost on
// the way. A frame is lost when a drop policy refuses it (dropped_busy), when a third frame
// comes while one is measured and one waits (queue_one holds one; dropped_busy too), or when
// its result comes after the history it belongs to was trimmed (too_late); the replay reports
// each count, and with any of them non-zero the rows differ by what the lost frames would have
// added (millimetres to metres: a lost frame is a missing update). Measured: a 60 s
// precontact_nav_realistic dataset replayed at 2x sensor speed lost none and ended equal to
// the offline replay (largest difference 0 m); at 40x it lost 48 of 59 frames.
#include <prenav/eval/run_log.hpp>
#include <prenav/eval/summary.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/nav/navigator.hpp>

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace prenav::replay {

struct ReplayConfig {
  std::string name = "replay";
  // The filter and the image update; the dataset's camera (intrinsics, T_BS) replaces the
  // renderer camera and the filter's mount, and the mode follows `realtime`.
  nav::NavigatorConfig navigator;
  io::DatasetOptions data;  // bad-input policy and gap threshold
  bool realtime = false;
  double speed = 1.0;          // realtime: sensor seconds per wall second
  double image_delay_s = 0.0;  // realtime: artificial extra processing time per frame (wall s)
};

/// Read a replay config file: a navigator config (nav::read_navigator_config: `navigator`,
/// `filter`, `image`) and
///   replay:                     # optional
///     name: flight_17
///     bad_input: fail           # fail | skip
///     max_gap_intervals: 1.5    # an IMU step longer than this many intervals is a gap
///     speed: 1.0                # --realtime pacing
///     image_delay_s: 0.0        # --realtime: artificial image-processing delay
///     max_delay_s: 30           # --realtime: the navigator's history_s (re-propagation span)
/// Errors: io::ConfigError (file:line:key). (prenav_replay also takes a simulator scenario:
/// sim::replay_config_of.)
ReplayConfig read_replay_config(const std::string& path,
                                const std::vector<std::string>& config_dirs);

struct ReplayResult {
  // Every logged row, with the estimate at its epoch given every measurement captured up to
  // it (real time: revised when a delayed measurement came in).
  eval::RunResult run;
  std::vector<filter::RelativeNavSolution> estimates;  // the estimates of those rows
  std::vector<std::int64_t> row_t_ns;                  // their timestamps
  std::vector<bool> row_has_truth;
  // Real time: the rows as logged at their time, before measurements still in flight.
  std::vector<eval::RunSample> available;
  int delayed_updates = 0;                   // real time: results applied by re-propagation
  std::size_t max_repropagated_samples = 0;  // real time: the longest re-propagation
  int waited = 0;                      // real time: frames that waited for the worker (queue_one)
  int dropped_busy = 0;                // real time: frames the frame policy dropped
  std::vector<io::DataIssue> skipped;  // dataset issues skipped (load and replay)
  std::vector<double> latency_ms;      // image-to-estimate, per image measured
  int images = 0;                      // image epochs
  int updates_applied = 0;
  bool interrupted = false;  // stopped by run()'s `stop` before the dataset's end
};

/// A logged row, its timestamp and the navigator's solution it came from.
using RowCallback = std::function<void(const eval::RunSample&, std::int64_t, const nav::Solution&)>;

class ReplayEngine {
 public:
  /// `measure` empty: nav::image_measurer_factory of the config's image when it has a model.
  /// `wrap`, when given, is applied to that factory once the dataset's camera is in it (a
  /// recorder for display: viz::recording_factory).
  using FactoryWrapper = std::function<nav::MeasurerFactory(nav::MeasurerFactory)>;
  ReplayEngine(ReplayConfig config, const io::Dataset& data, nav::MeasurerFactory measure = {},
               const FactoryWrapper& wrap = {});

  /// Replay the whole dataset. `on_row` sees each row as it is logged (with its time and the
  /// estimate it came from). Under the fail policy a bad record throws io::DatasetError after
  /// everything before it was replayed (partial() then holds those rows). `stop` (set from a
  /// signal handler, say) is checked before each IMU sample: once set, the frames in flight
  /// are applied and the rows so far returned, `interrupted` set.
  ReplayResult run(const RowCallback& on_row = {}, const std::atomic<bool>* stop = nullptr);
  const ReplayResult& partial() const { return result_; }
  const ReplayConfig& config() const { return config_; }
  /// The navigator of the replay in progress (its filter's receiver state, say), for the row
  /// callback; null outside run().
  const nav::RelativeNavigator* navigator() const { return navigator_; }

 private:
  ReplayConfig config_;
  const io::Dataset& data_;
  nav::MeasurerFactory factory_;
  ReplayResult result_;
  const nav::RelativeNavigator* navigator_ = nullptr;
};

/// The relative-navigation solution of a ground-truth record.
filter::RelativeNavSolution truth_solution(const io::TruthRecord& truth);

/// The summary info of a replay (one run) for eval::summarize.
eval::EnsembleInfo replay_info(const ReplayConfig& config, const io::Dataset& data);

}  // namespace prenav::replay
