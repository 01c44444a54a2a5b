#pragma once
// Shards of one ensemble (prenav_sim --shard I/N) joined into the summary of the whole.
#include <prenav/eval/run_log.hpp>

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace prenav::eval {

/// Read every DIR/runs/*.csv and DIR/summary.json of the shard folders, check they belong to
/// one ensemble (same scenario, seed, runs total), that no run appears twice and that every run
/// is there, and return the summary the unsharded ensemble gives (wall_s: the shards' sum).
/// Throws std::runtime_error with the reason otherwise. `runs` receives the runs.
nlohmann::json merge_shards(const std::vector<std::string>& dirs, std::vector<RunResult>* runs);

}  // namespace prenav::eval
