#pragma once
// The Monte Carlo runs of a scenario (thesis section 4.2). One run: the filter started at the
// truth (plus the configured initial errors), propagated by the corrupted IMU, updated at the
// sensor rate from truth images rendered at the jittered truth pose (or from the synthetic pose
// sensor), logged at every sensor / log epoch.
//
// Determinism: everything random in run r comes from run_seed(seed, r), so a run does not
// depend on which other runs were made, in which order, on which thread: a shard is a subset of
// run indices and the merged shards are exactly the unsharded ensemble. The only measured
// (non-deterministic) quantities are the update latencies.
#include <prenav/sim/scenario.hpp>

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

/// One logged epoch of one run. Relative position/attitude of the lead w.r.t. the wing body,
/// as filter::RelativeNavSolution has them.
struct RunSample {
  double t_s = 0.0;
  geo::Vec3 truth_p_W_m = geo::Vec3::Zero();    // C_e_W (p_L - p_W), truth
  geo::Vec3 est_p_W_m = geo::Vec3::Zero();      // ... estimate
  geo::Vec3 truth_rpy_deg = geo::Vec3::Zero();  // roll/pitch/yaw of C_L_W, truth
  geo::Vec3 est_rpy_deg = geo::Vec3::Zero();
  geo::Vec3 err_p_W_m = geo::Vec3::Zero();      // true minus estimate, wing body frame
  geo::Vec3 sigma_p_W_m = geo::Vec3::Zero();    // its filter 1-sigma
  geo::Vec3 err_att_W_deg = geo::Vec3::Zero();  // attitude error dphi (rotation vector, W)
  geo::Vec3 sigma_att_W_deg = geo::Vec3::Zero();
  geo::Vec3 res_p_n_m = geo::Vec3::Zero();    // position residual, estimate minus truth, NED
  geo::Vec3 res_rpy_deg = geo::Vec3::Zero();  // relative attitude residual, estimate - truth
  double nees = 0.0;                          // 6-dof relative pose NEES err^T cov_W^-1 err
  double nis = 0.0;                           // NaN: no update applied at this epoch
  double latency_ms = 0.0;                    // NaN: no update attempted at this epoch
  // none (no sensor epoch) | ok (accepted) | gated (refused by the NIS gate, or S not PD) |
  // dropout (no frame: image dropout) | an update::status_name (no measurement)
  std::string status = "none";
  std::string fault = "none";  // the injected frame fault (sim/faults.hpp fault_name)
};

struct RunResult {
  int run_index = 0;
  std::uint64_t run_seed = 0;
  std::vector<RunSample> samples;
};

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

class MonteCarlo {
 public:
  explicit MonteCarlo(Scenario scenario);
  ~MonteCarlo();
  MonteCarlo(const MonteCarlo&) = delete;
  MonteCarlo& operator=(const MonteCarlo&) = delete;

  /// One run, on the calling thread (with renderers of its own for an image scenario).
  RunResult run(int run_index) const;
  /// One run recorded as a dataset (io/dataset.hpp: IMU, the frames the image update saw,
  /// the truth at every epoch, the initial estimate). The estimator is fed the IMU samples as
  /// the dataset holds them (ns times, "%.17g" rates), so prenav_replay of the dataset with this
  /// scenario reproduces the returned run (issue 7). The writer must be made with
  /// replay.hpp's imu_sensor_info / camera_sensor_info of this scenario.
  RunResult run(int run_index, io::DatasetWriter& dataset) const;

  /// The runs `run_indices`, on `threads` threads. `on_done` is called once per finished run,
  /// serialised (one at a time), from the worker threads. Results come back in the order of
  /// `run_indices`. A run that throws stops the ensemble after the runs in flight finish; the
  /// exception is rethrown here. When `interrupt` is given and becomes true (a signal handler
  /// sets it), no further run starts and the runs in flight are abandoned at their next
  /// epoch; only the finished runs come back (still in the order of `run_indices`).
  std::vector<RunResult> run_all(const std::vector<int>& run_indices, int threads,
                                 const std::function<void(const RunResult&)>& on_done = {},
                                 const std::atomic<bool>* interrupt = nullptr) const;

  const Scenario& scenario() const { return scenario_; }

 private:
  RunResult run_with(int run_index, SensorRig* rig, const std::atomic<bool>* interrupt = nullptr,
                     io::DatasetWriter* dataset = nullptr) const;
  std::unique_ptr<SensorRig> make_rig() const;
  Scenario scenario_;
  std::unique_ptr<TruthTables> truth_;
  struct Meshes;
  std::unique_ptr<Meshes> meshes_;
};

}  // namespace prenav::sim
