#include <prenav/eval/merge.hpp>
#include <prenav/eval/summary.hpp>

#include <algorithm>
#include <filesystem>
#include <set>
#include <stdexcept>

namespace prenav::eval {

namespace fs = std::filesystem;
using nlohmann::json;

json merge_shards(const std::vector<std::string>& dirs, std::vector<RunResult>* runs_out) {
  if (dirs.empty()) throw std::runtime_error("--merge needs at least one shard folder");
  EnsembleInfo info;
  bool first = true;
  double wall_s = 0.0;
  std::vector<RunResult> runs;
  std::set<int> seen;
  for (const std::string& dir : dirs) {
    const std::string summary_path = (fs::path(dir) / "summary.json").string();
    const json s = read_json(summary_path);
    const auto get = [&](const char* key) {
      if (!s.contains(key)) throw std::runtime_error(summary_path + ": no '" + key + "'");
      return s.at(key);
    };
    EnsembleInfo here;
    here.scenario = get("scenario").get<std::string>();
    here.description = get("description").get<std::string>();
    here.sensor = get("sensor").get<std::string>();
    here.imu = get("imu").get<std::string>();
    here.seed = get("seed").get<std::uint64_t>();
    here.duration_s = get("duration_s").get<double>();
    here.sensor_rate_hz = get("image_rate_hz").get<double>();
    here.runs_total =
        s.contains("runs_total") ? s.at("runs_total").get<int>() : get("runs").get<int>();
    if (s.contains("integrity") && s.at("integrity").contains("image_dropout_end_s") &&
        s.at("integrity").at("image_dropout_end_s").is_number()) {
      here.image_dropout_end_s = s.at("integrity").at("image_dropout_end_s").get<double>();
    }
    if (first) {
      info = here;
      first = false;
    } else if (here.scenario != info.scenario || here.seed != info.seed ||
               here.runs_total != info.runs_total || here.sensor != info.sensor ||
               here.duration_s != info.duration_s) {
      throw std::runtime_error(summary_path + ": not a shard of the same ensemble as " +
                               dirs.front() + " (scenario, seed, runs and duration must agree)");
    }
    wall_s += get("wall_s").is_number() ? get("wall_s").get<double>() : 0.0;
    const fs::path run_dir = fs::path(dir) / "runs";
    if (!fs::is_directory(run_dir)) throw std::runtime_error(run_dir.string() + ": no such folder");
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(run_dir)) {
      if (e.path().extension() == ".csv") files.push_back(e.path().string());
    }
    std::sort(files.begin(), files.end());
    for (const std::string& file : files) {
      RunResult r = read_run_csv(file);
      if (!seen.insert(r.run_index).second) {
        throw std::runtime_error(file + ": run " + std::to_string(r.run_index) + " appears twice");
      }
      runs.push_back(std::move(r));
    }
  }
  for (int r = 0; r < info.runs_total; ++r) {
    if (!seen.count(r)) {
      throw std::runtime_error("run " + std::to_string(r) + " of " +
                               std::to_string(info.runs_total) + " is in none of the shards");
    }
  }
  if (static_cast<int>(seen.size()) != info.runs_total) {
    throw std::runtime_error("the shards hold runs beyond the ensemble's " +
                             std::to_string(info.runs_total));
  }
  info.shard.clear();
  json j = summarize(info, runs, wall_s);
  if (runs_out) *runs_out = std::move(runs);
  return j;
}

}  // namespace prenav::eval
