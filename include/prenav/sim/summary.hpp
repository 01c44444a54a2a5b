#pragma once
// Ensemble statistics of Monte Carlo runs, the per-run CSV files and summary.json.
//
// Merging shards is exact: each run's CSV holds every number with max_digits10 ("%.17g"), so
// reading it back gives the very doubles the run produced, and the summary is always computed
// from the runs sorted by run index, so the same runs give the same summary bit for bit however
// they were sharded. Two fields are measured wall times and differ from one execution to the
// next: update_latency_ms and wall_s.
#include <prenav/sim/monte_carlo.hpp>

#include <nlohmann/json.hpp>

#include <limits>
#include <string>
#include <vector>

namespace prenav::sim {

/// What a summary says about where its runs came from.
struct EnsembleInfo {
  std::string scenario;
  std::string description;
  std::string sensor;
  std::string imu;
  int runs_total = 0;  // runs of the whole (unsharded) ensemble
  std::uint64_t seed = 0;
  double duration_s = 0.0;
  double sensor_rate_hz = 0.0;
  std::string shard;  // "I/N" for a shard, empty for the whole ensemble
  // End of the image dropout window (s after the start; NaN when none): the summary reports
  // how long the errors took to return inside 1 sigma after it.
  double image_dropout_end_s = std::numeric_limits<double>::quiet_NaN();

  static EnsembleInfo of(const Scenario& s);
};

/// The quantile q of chi-square with k degrees of freedom (regularised incomplete gamma,
/// inverted by bisection; 1e-10 relative).
double chi2_quantile(double q, double k);

/// Write one run as CSV (a '#' comment line with the run index and seed, a header, one row per
/// epoch). Throws std::runtime_error when the file cannot be written.
void write_run_csv(const std::string& path, const std::string& scenario, const RunResult& run);
/// Read it back exactly. Throws std::runtime_error naming the file and line for a malformed one.
RunResult read_run_csv(const std::string& path);

/// The ensemble statistics of `runs` (any order; sorted by run index inside). All runs must have
/// the same epochs. `wall_s` is stored as given. Its "integrity" block counts the update
/// outcomes (accepted, gated, no_target, search_failed, dropout), the injected faults and how
/// many of the corrupted frames were accepted, and the divergent runs: a run diverges when an
/// error component (relative position or attitude, W) stays beyond 3 filter sigmas for more
/// than 5 s.
nlohmann::json summarize(const EnsembleInfo& info, std::vector<RunResult> runs, double wall_s);

/// Read every DIR/runs/*.csv and DIR/summary.json of the shard folders, check they belong to
/// one ensemble (same scenario, seed, runs total), that no run appears twice and that every run
/// is there, and return the summary the unsharded ensemble gives (wall_s: the shards' sum).
/// Throws std::runtime_error with the reason otherwise. `runs` receives the runs.
nlohmann::json merge_shards(const std::vector<std::string>& dirs, std::vector<RunResult>* runs);

/// The file name of run r inside DIR/runs.
std::string run_file_name(int run_index);

/// Write JSON with a trailing newline (throws std::runtime_error on failure).
void write_json(const std::string& path, const nlohmann::json& j);
nlohmann::json read_json(const std::string& path);

}  // namespace prenav::sim
