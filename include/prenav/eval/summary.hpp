#pragma once
// The ensemble summary of runs (eval/run_log.hpp) as summary.json: errors, consistency (NEES,
// NIS), update outcomes, integrity, latency.
//
// Deterministic: the summary is computed from the runs sorted by run index, so the same runs
// give the same summary bit for bit however they were sharded (eval/merge.hpp). Two fields are
// measured wall times and differ from one execution to the next: update_latency_ms and wall_s.
#include <prenav/eval/run_log.hpp>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace prenav::eval {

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
};

/// The ensemble statistics of `runs` (any order; sorted by run index inside). All runs must
/// have the same epochs. `wall_s` is stored as given. Its "integrity" block counts the update
/// outcomes (accepted, gated, no_target, search_failed, dropout), the injected faults and how
/// many of the corrupted frames were accepted, and the divergent runs: a run diverges when an
/// error component (relative position or attitude, W) stays beyond 3 filter sigmas for more
/// than 5 s.
nlohmann::json summarize(const EnsembleInfo& info, std::vector<RunResult> runs, double wall_s);

/// Write JSON with a trailing newline, atomically (io/atomic_file.hpp); std::runtime_error on
/// failure (a value JSON cannot encode, such as text that is not UTF-8, or an unwritable path),
/// the old file untouched.
void write_json(const std::string& path, const nlohmann::json& j);
nlohmann::json read_json(const std::string& path);

}  // namespace prenav::eval
