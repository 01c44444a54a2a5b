#pragma once
// Replay of a recorded (or simulated) dataset (io/dataset.hpp) through the estimator: the
// RelativeNavFilter propagated by the dataset's IMU and updated from its camera frames by the
// image update, logged as the Monte Carlo simulator logs a run (sim::RunSample rows, so the
// sim's CSV, summary and plots apply), at every image and every ground-truth timestamp.
//
// Order of operations at an epoch is the simulator's (monte_carlo.cpp): propagate every IMU
// sample up to the epoch's timestamp, then (image epoch) predicted measurement, prior
// covariance, image update, filter update, then propagate_covariance() and log. IMU times are
// t_ns 1e-9 and each interval comes from consecutive timestamps (io::imu_sample_of), so a
// dataset written by io::DatasetWriter from the very samples a simulated estimator saw
// reproduces its estimates exactly.
//
// Real time (config.realtime): the IMU is paced at sensor time (times `speed`), the image update
// runs on its own thread (which creates its own renderers: GL contexts are per thread) while
// IMU propagation goes on, and each image measurement is applied at its capture time, as a
// delayed measurement: the filter is snapshot at the capture (after the prior of the
// measurement is taken), the IMU samples and epoch marks after it are kept (preallocated
// buffer), and when the result arrives the snapshot is restored, updated and re-propagated
// through them. That is the same sequence of operations as the non-delayed replay, so once every
// result is in, the estimate is the non-delayed one; rows logged while a measurement is pending
// hold the estimate available then (without it). The reported latency of an image is the wall
// time from its capture (paced) to the moment its measurement is in the estimate. A second
// image captured while one is in flight is measured from the prior available then (its result
// is applied the same way, in order), which is where real time can differ from the
// non-delayed replay.
#include <prenav/filter/config.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/sim/monte_carlo.hpp>
#include <prenav/sim/scenario.hpp>
#include <prenav/sim/summary.hpp>
#include <prenav/update/image_update.hpp>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace prenav::sim {

struct ReplayConfig {
  std::string name = "replay";
  filter::FilterConfig filter;      // its camera mount is replaced by the dataset's T_BS
  std::string model_path;           // prediction model sidecar; empty: no image update
  render::RendererConfig renderer;  // its camera is replaced by the dataset's intrinsics
  update::UpdateConfig update;
  geo::Vec6 extra_R_sigma = geo::Vec6::Zero();  // added (squared) to R's diagonal, e.g. the
                                                // sim's truth-image jitter (add_to_R)
  io::DatasetOptions data;                      // bad-input policy and gap threshold
  bool realtime = false;
  double speed = 1.0;          // realtime: sensor seconds per wall second
  double image_delay_s = 0.0;  // realtime: artificial extra processing time (wall s)
  double max_delay_s = 30.0;   // realtime: sensor time the re-propagation buffer holds
};

/// Read a replay config file:
///   replay:                     # optional
///     name: flight_17
///     bad_input: fail           # fail | skip
///     max_gap_intervals: 1.5    # an IMU step longer than this many intervals is a gap
///     speed: 1.0                # --realtime pacing
///     image_delay_s: 0.0        # --realtime: artificial image-processing delay
///     max_delay_s: 30
///   filter: {...}               # filter::load_filter_config (presets: file's folder first)
///   image:                      # optional; without it IMU only
///     model: ../assets/kc135r.yaml   # relative to this file
///     renderer: {...}           # optional, render::RendererConfig::from_config
///     update: {...}             # optional, update::UpdateConfig::from_config
///     extra_R_sigma_position_m: [0, 0, 0]
///     extra_R_sigma_attitude_deg: [0, 0, 0]
/// or a scenario file of the simulator (top-level `scenario`): its filter and image sensor
/// (jitter added to R when its add_to_R) are taken, so a simulated dataset replays with the
/// configuration that made it. Errors: io::ConfigError (file:line:key).
ReplayConfig read_replay_config(const std::string& path,
                                const std::vector<std::string>& config_dirs);

/// The image update of one thread: measure(predicted, prior covariance, frame, t_s).
using MeasureFn = std::function<update::UpdateResult(const geo::RelativePose&, const geo::Mat6&,
                                                     const cv::Mat&, double)>;
/// Makes a MeasureFn on the calling thread (renderers live on the thread that made them).
using MeasureFactory = std::function<MeasureFn()>;
/// Renderer pyramid + ImageUpdater of config.model_path at `camera` (model loaded once, here).
MeasureFactory image_updater_factory(const ReplayConfig& config,
                                     const render::CameraIntrinsics& camera);

struct ReplayResult {
  // Every logged row, with the estimate at its epoch given every measurement captured up to
  // it (real time: rewritten when a delayed measurement comes in; equals the non-delayed
  // replay's rows).
  RunResult run;
  std::vector<filter::RelativeNavSolution> estimates;  // the estimates of those rows
  std::vector<std::int64_t> row_t_ns;                  // their timestamps
  std::vector<bool> row_has_truth;
  // Real time: the rows as logged at their time, before measurements still in flight.
  std::vector<RunSample> available;
  int delayed_updates = 0;              // real time: results applied after re-propagation
  std::size_t max_buffered_events = 0;  // real time: longest re-propagation
  int overlapped = 0;  // real time: frames captured while another was still being measured
  std::vector<io::DataIssue> skipped;  // dataset issues skipped (load and replay)
  std::vector<double> latency_ms;      // image-to-estimate, per image measured
  int images = 0;                      // image epochs
  int updates_applied = 0;
};

using RowCallback =
    std::function<void(const RunSample&, std::int64_t, const filter::RelativeNavSolution&)>;

class ReplayEngine {
 public:
  /// `measure` empty: image_updater_factory(config, camera) when config.model_path is set.
  ReplayEngine(ReplayConfig config, const io::Dataset& data, MeasureFactory measure = {});
  ~ReplayEngine();
  ReplayEngine(const ReplayEngine&) = delete;
  ReplayEngine& operator=(const ReplayEngine&) = delete;

  /// Replay the whole dataset. `on_row` sees each row as it is logged (with its time and the
  /// estimate it came from). Under the fail policy a
  /// bad record throws io::DatasetError after everything before it was replayed (partial()
  /// then holds those rows).
  ReplayResult run(const RowCallback& on_row = {});
  const ReplayResult& partial() const { return result_; }
  const ReplayConfig& config() const { return config_; }

 private:
  ReplayConfig config_;
  const io::Dataset& data_;
  MeasureFactory factory_;
  ReplayResult result_;
};

/// The imu0/sensor.yaml of a scenario's IMU (rate, Kalibr noise, preset name) and the
/// cam0/sensor.yaml of its image sensor (none unless the sensor is `image`), for
/// io::DatasetWriter.
io::ImuSensorInfo imu_sensor_info(const Scenario& s);
std::optional<io::CameraSensorInfo> camera_sensor_info(const Scenario& s);

/// The relative-navigation solution of a ground-truth record.
filter::RelativeNavSolution truth_solution(const io::TruthRecord& truth);

/// The summary info of a replay (one run) for sim::summarize.
EnsembleInfo replay_info(const ReplayConfig& config, const io::Dataset& data);

}  // namespace prenav::sim
