#pragma once
// The Monte Carlo runs of a scenario (thesis section 4.2). One run: the navigator
// (nav/navigator.hpp, synchronous) started at the truth (plus the configured initial errors),
// fed the corrupted IMU and, at the sensor rate, truth images rendered at the jittered truth
// pose (or the synthetic pose sensor's measurements), logged at every sensor / log epoch
// (eval/run_log.hpp).
//
// Determinism: everything random in run r comes from run_seed(seed, r), so a run does not
// depend on which other runs were made, in which order, on which thread: a shard is a subset of
// run indices and the merged shards are exactly the unsharded ensemble. The only measured
// (non-deterministic) quantities are the update latencies.
#include <prenav/eval/run_log.hpp>
#include <prenav/eval/summary.hpp>
#include <prenav/nav/navigator.hpp>
#include <prenav/sim/scenario.hpp>

#include <opencv2/core.hpp>

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace prenav::io {
class DatasetWriter;
}

namespace prenav::sim {

/// What the summary of a scenario's ensemble says about it (eval/summary.hpp).
eval::EnsembleInfo ensemble_info(const Scenario& s);

/// The filter's initial covariance in a scenario: the filter's P0 (Table 4.2, the IMU bias
/// sigmas), its lead position and attitude enlarged to the scenario's random initial lead
/// errors where initial_error.enlarge_covariance asks for it (section 4.2.2).
filter::Mat24 initial_covariance(const Scenario& s);

/// The seed of run `run_index` (splitmix64 of the pair): independent of every other run.
std::uint64_t run_seed(std::uint64_t seed, int run_index);
/// The run indices of shard `shard` of `shards` (0-based): r with r % shards == shard.
std::vector<int> shard_runs(int runs, int shard, int shards);

/// The truth shared by every run of a scenario (deterministic: trajectory, formation, ideal IMU
/// samples, truth at the epochs), built once.
class TruthTables;

/// The renderers and the image updater of one thread (GL contexts are per thread); created by
/// the thread that uses it, reused for its runs.
class SensorRig;

/// What one run shows as it goes (prenav_sim --overlay, --mcap). Neither changes the run:
/// `wrap` gets the run's image measurer and returns one that forwards to it (a recorder);
/// `on_row` sees every logged row with the estimate it came from, the truth at its epoch,
/// the receiver's estimated state, the capture time of the row's frame and the frame as
/// delivered (empty without one, e.g. a dropout).
struct RunObserver {
  std::function<std::unique_ptr<nav::FrameMeasurer>(nav::FrameMeasurer*)> wrap;
  std::function<void(const eval::RunSample&, const nav::Solution&,
                     const filter::RelativeNavSolution& truth, const ins::NavState& receiver,
                     double frame_t_s, const cv::Mat& frame)>
      on_row;
};

class MonteCarlo {
 public:
  explicit MonteCarlo(Scenario scenario);
  ~MonteCarlo();
  MonteCarlo(const MonteCarlo&) = delete;
  MonteCarlo& operator=(const MonteCarlo&) = delete;

  /// One run, on the calling thread (with renderers of its own for an image scenario).
  eval::RunResult run(int run_index) const;
  /// One run recorded as a dataset (io/dataset.hpp: IMU, the frames the image update saw,
  /// the truth at every epoch, the initial estimate). The estimator is fed the IMU samples as
  /// the dataset holds them (ns times, "%.17g" rates), so prenav_replay of the dataset with this
  /// scenario reproduces the returned run (issue 7). The writer must be made with
  /// replay.hpp's imu_sensor_info / camera_sensor_info of this scenario.
  eval::RunResult run(int run_index, io::DatasetWriter& dataset) const;
  /// One run watched by `observer` (and recorded as a dataset too when `dataset` is given).
  eval::RunResult run(int run_index, const RunObserver& observer,
                      io::DatasetWriter* dataset = nullptr) const;

  /// The runs `run_indices`, on `threads` threads. `on_done` is called once per finished run,
  /// serialised (one at a time), from the worker threads. Results come back in the order of
  /// `run_indices`. A run that throws stops the ensemble after the runs in flight finish; the
  /// exception is rethrown here. When `interrupt` is given and becomes true (a signal handler
  /// sets it), no further run starts and the runs in flight are abandoned at their next
  /// epoch; only the finished runs come back (still in the order of `run_indices`).
  std::vector<eval::RunResult> run_all(
      const std::vector<int>& run_indices, int threads,
      const std::function<void(const eval::RunResult&)>& on_done = {},
      const std::atomic<bool>* interrupt = nullptr) const;

  const Scenario& scenario() const { return scenario_; }

 private:
  eval::RunResult run_with(int run_index, SensorRig* rig,
                           const std::atomic<bool>* interrupt = nullptr,
                           io::DatasetWriter* dataset = nullptr,
                           const RunObserver* observer = nullptr) const;
  std::unique_ptr<SensorRig> make_rig() const;
  Scenario scenario_;
  std::unique_ptr<TruthTables> truth_;
  struct Meshes;
  std::unique_ptr<Meshes> meshes_;
};

}  // namespace prenav::sim
