#pragma once
// The log of one run of the estimator against a truth: one row per logged epoch, what the
// simulator's Monte Carlo runs (sim/) and a dataset replay with ground truth (replay/) both
// write, and what the ensemble summary (eval/summary.hpp) reads.
//
// CSV (OUT/runs/run_NNNN.csv): a '#' line with the scenario, run index and seed; a header;
// one row per epoch with every number "%.17g" (read back as the very doubles written, so
// shards merge exactly) and the outcome and fault names last. Written to a temporary file and
// renamed: a run file is complete or absent.
#include <prenav/filter/state.hpp>
#include <prenav/geo/relative_pose.hpp>
#include <prenav/io/enum_names.hpp>
#include <prenav/nav/outcome.hpp>

#include <cstdint>
#include <limits>
#include <ostream>
#include <string>
#include <vector>

namespace prenav::nav {
struct Integrity;
}

namespace prenav::eval {

/// What was done to a frame before the estimator saw it (sim/faults.hpp injects these; a
/// replayed frame has none).
enum class FrameFault : std::uint8_t { kNone, kBlank, kOccluded, kStale, kDropout };
inline constexpr io::EnumName<FrameFault> kFrameFaultNames[] = {{FrameFault::kNone, "none"},
                                                                {FrameFault::kBlank, "blank"},
                                                                {FrameFault::kOccluded, "occluded"},
                                                                {FrameFault::kStale, "stale"},
                                                                {FrameFault::kDropout, "dropout"}};
inline const char* fault_name(FrameFault f) { return io::name_of(kFrameFaultNames, f); }
inline std::ostream& operator<<(std::ostream& os, FrameFault f) { return os << fault_name(f); }
/// Blank, occluded and stale frames are corrupted: an estimator must not accept them.
inline bool corrupted(FrameFault f) {
  return f == FrameFault::kBlank || f == FrameFault::kOccluded || f == FrameFault::kStale;
}

/// One logged epoch of one run: the relative position and attitude of the lead w.r.t. the
/// wing body, as filter::RelativeNavSolution has them, and their errors. Truth fields are NaN
/// where there is no truth (a replay row between ground-truth records).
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
  // The navigator's health at this epoch: vision reported good (Health::vision_ok); NaN
  // where not known (a run file of the first layout).
  double vision_ok = std::numeric_limits<double>::quiet_NaN();
  // The image update's own measurement at this epoch (NaN when none was made), apart from
  // the filter: its error against the true relative pose, geo::RelativePose's perturbation
  // [ds_c (m); dphi_c (deg)] in camera axes; the sigmas of its R alone, and of R plus the
  // consider parameters' share B P_cc B^T (what the filter takes its error to be).
  geo::Vec6 meas_err = geo::Vec6::Constant(std::numeric_limits<double>::quiet_NaN());
  geo::Vec6 meas_sigma_R = geo::Vec6::Constant(std::numeric_limits<double>::quiet_NaN());
  geo::Vec6 meas_sigma_total = geo::Vec6::Constant(std::numeric_limits<double>::quiet_NaN());
  // Integrity (nav::Integrity): protection levels, the phase's alert limit, the alert (1/0);
  // NaN where not known (run files before layout 3, replays without a navigator).
  geo::Vec3 pl_W_m = geo::Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  double pl_radial_m = std::numeric_limits<double>::quiet_NaN();
  geo::Vec3 pl_att_W_deg = geo::Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
  double alert_limit_m = std::numeric_limits<double>::quiet_NaN();
  double integrity_alert = std::numeric_limits<double>::quiet_NaN();
  nav::FrameOutcome status = nav::FrameOutcome::kNone;
  FrameFault fault = FrameFault::kNone;
};

struct RunResult {
  int run_index = 0;
  std::uint64_t run_seed = 0;
  std::vector<RunSample> samples;
};

/// The row of an estimate at one epoch, scored against `truth` (nullptr: no truth, the truth
/// fields NaN); status none, nis and latency NaN.
RunSample make_row(const filter::RelativeNavSolution& estimate,
                   const filter::RelativeNavSolution* truth);

/// Fill a row's meas_ fields: the measurement's error against `truth` (the pose it should have
/// found) and its sigmas, of R alone and of R + B P_cc B^T (P_cc: the filter's consider
/// covariance, filter::ConsiderConfig::covariance()).
void set_measurement(RunSample& row, const geo::RelativePoseMeasurement& z,
                     const geo::RelativePose& truth, const filter::MatC& P_cc);
/// Copy the fields a row's later rewrite (a revision) must keep: status, nis, latency,
/// vision_ok, meas_.
void keep_frame_fields(RunSample& to, const RunSample& from);

/// Fill a row's integrity fields from a solution's.
void set_integrity(RunSample& row, const nav::Integrity& integrity);

/// Write one run as CSV (see above). `source` names what made it (a scenario). Throws
/// std::runtime_error when the file cannot be written (an existing file is left as it was).
void write_run_csv(const std::string& path, const std::string& source, const RunResult& run);
/// Read it back exactly (also files of the earlier layout without the meas_ columns: those
/// are NaN). Throws std::runtime_error naming the file and line for a malformed one.
RunResult read_run_csv(const std::string& path);

/// The file name of run r inside OUT/runs.
std::string run_file_name(int run_index);

}  // namespace prenav::eval
