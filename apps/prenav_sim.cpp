// prenav_sim: Monte Carlo simulation of vision-aided relative navigation (thesis section 4.2).
//
//   prenav_sim [CONFIG.yaml] [--runs N] [--seed S] [--out DIR] [--threads T] [--shard I/N]
//   prenav_sim --merge DIR... [--out DIR]
//   prenav_sim [CONFIG.yaml] --write-dataset DIR [--runs N] [--seed S] [--out DIR]
//   prenav_sim [CONFIG.yaml] --overlay DIR [--overlay-png] [--mcap FILE] [...]
//
// --write-dataset DIR runs one run (the first selected: run 0, or the shard's first) recorded
// as an ASL/EuRoC dataset in DIR (io/dataset.hpp: IMU, the frames the image update saw, truth,
// initial state); `prenav_replay DIR --config CONFIG.yaml` reproduces that run's estimates.
// With it --runs N > 1 is refused (exit 2): a dataset is one run.
//
// --overlay DIR and --mcap FILE show the first selected run (viz/visualiser.hpp: the overlay
// video, the MCAP file); it runs first, on the calling thread, the others as usual after it.
// Its estimates are those of the run without them (the recorder forwards every call).
//
// Per run DIR/runs/run_NNNN.csv (written as soon as the run finishes), then DIR/summary.json
// and the plots DIR/plots/*.png (scripts/plot_sim.py, matplotlib). Exit status: 0 done,
// 2 bad input (a config error names file:line:key), 1 a failure while running, 3 the ensemble
// ran but its sensor never had one update applied in any run (every figure is then the
// unaided inertial solution: said loudly, and summary.json has "no_update_applied": true),
// 128 + the signal number after SIGINT or SIGTERM (130, 143): the finished runs' CSVs are kept
// and DIR/summary.json summarises them, marked "partial": true.
#include <prenav/eval/merge.hpp>
#include <prenav/eval/run_log.hpp>
#include <prenav/eval/summary.hpp>
#include <prenav/io/config.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/io/dataset_writer.hpp>
#include <prenav/render/egl_context.hpp>
#include <prenav/render/model.hpp>
#include <prenav/sim/monte_carlo.hpp>
#include <prenav/sim/progress.hpp>
#include <prenav/sim/scenario.hpp>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "cli.hpp"
#include "viz_cli.hpp"
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr int kNoUpdateApplied = 3;  // see the exit statuses above

using prenav::apps::kBadInput;

using prenav::apps::g_interrupted;
using prenav::apps::g_signal;
using prenav::apps::signal_name;

std::optional<std::string> find_default_scenario() {
  for (const std::string& d : prenav::apps::config_dirs()) {
    const fs::path p = fs::path(d) / "scenarios" / "precontact_nav_realistic.yaml";
    if (fs::exists(p)) return p.string();
  }
  return std::nullopt;
}

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// The plots come from matplotlib in scripts/plot_sim.py, run by the Debian interpreter that
// install-deps.sh gave python3-matplotlib.
// Run `run_index` watched (--overlay, --mcap): its result appended to `results`, the
// visualiser returned for finish().
std::unique_ptr<prenav::viz::Visualiser> watched_run(const prenav::sim::MonteCarlo& mc,
                                                     int run_index,
                                                     const prenav::viz::VizOptions& options,
                                                     std::vector<prenav::eval::RunResult>* results,
                                                     prenav::io::DatasetWriter* dataset = nullptr) {
  const prenav::sim::Scenario& s = mc.scenario();
  const prenav::nav::NavigatorConfig nc = prenav::sim::navigator_config(s);
  auto viz = std::make_unique<prenav::viz::Visualiser>(
      options, nullptr, prenav::render::load_model(nc.image.model_path), nc.image.renderer,
      nc.filter.camera, s.name + " run " + std::to_string(run_index), "estimate");
  const std::shared_ptr<prenav::viz::FrameRecords> records = viz->records();
  std::optional<double> t0_s;
  prenav::sim::RunObserver observer;
  observer.wrap = [records](prenav::nav::FrameMeasurer* m) {
    return std::make_unique<prenav::viz::RecordingMeasurer>(m, records);
  };
  observer.on_row = [&](const prenav::eval::RunSample& row, const prenav::nav::Solution& est,
                        const prenav::filter::RelativeNavSolution& truth,
                        const prenav::ins::NavState& receiver, double frame_t_s,
                        const cv::Mat& frame) {
    if (!t0_s) t0_s = row.t_s;
    prenav::viz::VizRow v;
    v.t_ns = static_cast<std::int64_t>(std::llround(row.t_s * 1e9));
    v.t_s = row.t_s - *t0_s;
    v.frame_t_s = frame_t_s;
    v.sample = &row;
    v.estimate = &est;
    v.truth = &truth;
    v.receiver = &receiver;
    v.pixels = frame;
    viz->row(v);
  };
  results->push_back(mc.run(run_index, observer, dataset));
  return viz;
}

void make_plots(const std::string& out_dir, const std::string& script) {
  if (!fs::exists(script)) {
    fmt::print(stderr, "prenav_sim: no plot script at {}; plots skipped\n", script);
    return;
  }
  const std::string cmd = "/usr/bin/python3 " + shell_quote(script) + " " + shell_quote(out_dir);
  if (std::system(cmd.c_str()) != 0) {
    fmt::print(stderr, "prenav_sim: plotting failed ({}); the CSV and JSON results stand\n", cmd);
  }
}

void print_summary(const json& s) {
  // A figure not computed is null in the summary: said so, never printed as "nan".
  const auto v3 = [&](const json& a) {
    if (!a.is_array() || a.size() != 3 || !a[0].is_number() || !a[1].is_number() ||
        !a[2].is_number()) {
      return std::string("not computed");
    }
    return fmt::format("[{:.3f}, {:.3f}, {:.3f}]", a[0].get<double>(), a[1].get<double>(),
                       a[2].get<double>());
  };
  fmt::print("{}: {} runs, sensor {}, IMU {}\n", s["scenario"].get<std::string>(),
             s["runs"].get<int>(), s["sensor"].get<std::string>(), s["imu"].get<std::string>());
  fmt::print("  position error RMS (W, m)   {}\n", v3(s["position_error_m"]["rms"]));
  fmt::print("  max |ensemble mean| (m)     {}\n", v3(s["position_error_m"]["max_abs_mean"]));
  fmt::print("  max ensemble sigma (m)      {}{}\n", v3(s["position_error_m"]["max_sigma"]),
             s["runs"].get<int>() < 2 ? " (needs 2 runs or more)" : "");
  fmt::print("  attitude RMS (deg)          {}\n", v3(s["attitude_error_deg"]["rms"]));
  if (s["position_error_m"]["rms_steady"][0].is_number()) {
    fmt::print("  from {:.0f} s on: position RMS {} m, attitude RMS {} deg\n",
               s["position_error_m"]["steady_from_s"].get<double>(),
               v3(s["position_error_m"]["rms_steady"]), v3(s["attitude_error_deg"]["rms_steady"]));
  }
  const json& n = s["nees"];
  if (n["mean"].is_number()) {
    fmt::print(
        "  NEES mean {:.2f} (95% bounds of the ensemble mean {:.2f} .. {:.2f}), inside at {:.0f}% "
        "of epochs\n",
        n["mean"].get<double>(), n["mean_lower"].get<double>(), n["mean_upper"].get<double>(),
        100.0 * n["fraction_inside"].get<double>());
  }
  const json& nis = s["nis"];
  if (nis["mean"].is_number()) {
    fmt::print(
        "  NIS mean {:.2f} of {} updates (95% bounds of the mean {:.2f} .. {:.2f}; of one "
        "sample {:.2f} .. {:.2f}, inside {:.0f}%)\n",
        nis["mean"].get<double>(), nis["count"].get<int>(), nis["mean_lower"].get<double>(),
        nis["mean_upper"].get<double>(), nis["sample_lower"].get<double>(),
        nis["sample_upper"].get<double>(), 100.0 * nis["fraction_inside"].get<double>());
  }
  const json& l = s["update_latency_ms"];
  if (l["median"].is_number()) {
    fmt::print("  update latency median {:.1f} ms, p95 {:.1f} ms; updates {}/{} applied\n",
               l["median"].get<double>(), l["p95"].get<double>(),
               s["updates"]["applied"].get<int>(), s["updates"]["attempted"].get<int>());
  }
  if (s.contains("integrity")) {
    const json& i = s["integrity"];
    fmt::print(
        "  updates: accepted {}, gated {} (NIS {}, occlusion {}, repeated frame {}), no target {}, "
        "search failed {}, dropout {}; divergent runs {}\n",
        i["accepted"].get<int>(), i["gated"].get<int>(), i["gated_by"]["nis"].get<int>(),
        i["gated_by"]["occlusion"].get<int>(), i["gated_by"]["repeated_frame"].get<int>(),
        i["no_target"].get<int>(), i["search_failed"].get<int>(), i["dropout"].get<int>(),
        i["divergent_runs"].get<int>());
    if (i["corrupted_frames"].get<int>() > 0) {
      fmt::print("  corrupted frames {}, accepted {} ({:.1f}% rejected)\n",
                 i["corrupted_frames"].get<int>(), i["corrupted_accepted"].get<int>(),
                 100.0 * i["corrupted_rejected_fraction"].get<double>());
    }
    if (i.contains("overconfident_max_s") && i["overconfident_max_s"].is_number()) {
      fmt::print(
          "  beyond 3 sigma while vision reported good: longest {:.0f} s, {} run(s) over 5 s\n",
          i["overconfident_max_s"].get<double>(), i["overconfident_runs"].get<int>());
    }
    if (i["image_dropout_recovery_s"].is_number()) {
      fmt::print("  back inside 1 sigma {:.1f} s after the image dropout\n",
                 i["image_dropout_recovery_s"].get<double>());
    }
  }
  if (s.contains("protection") && s["protection"].value("epochs", 0) > 0) {
    const nlohmann::json& p = s["protection"];
    fmt::print(
        "  protection levels ({} epochs): hazardously misleading {} (error beyond PL, no alert), "
        "largest error/PL {:.2f}; available {:.1f}% (no alert), false alerts {:.1f}%\n",
        p["epochs"].get<long>(), p["hmi_epochs"].get<long>(),
        p["max_error_over_pl_without_alert"].get<double>(), 100.0 * p["availability"].get<double>(),
        100.0 * p["false_alert_fraction"].get<double>());
    const nlohmann::json& f = p["time_to_first_accepted_frame"];
    fmt::print("  first accepted frame: {} of {} runs{}\n",
               f["runs_with_an_accepted_frame"].get<int>(),
               f["runs_with_an_accepted_frame"].get<int>() + f["runs_never_accepted"].get<int>(),
               f["median_s"].is_number()
                   ? fmt::format(", median {:.1f} s, latest {:.1f} s", f["median_s"].get<double>(),
                                 f["max_s"].get<double>())
                   : std::string());
  }
  fmt::print("  wall {:.1f} s\n", s["wall_s"].get<double>());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Monte Carlo simulation of vision-aided relative navigation behind a tanker "
      "(predictive rendering, Weaver 2009 section 4.2)"};
  std::string config;
  std::optional<int> runs;
  std::optional<long> seed;
  std::string out;
  int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::string shard_text;
  std::vector<std::string> merge_dirs;
  bool no_plots = false;
  std::string plot_script = std::string(PRENAV_SOURCE_DIR) + "/scripts/plot_sim.py";
  app.add_option("config", config,
                 "scenario YAML (default: config/scenarios/precontact_nav_realistic.yaml)");
  app.add_option("--runs", runs, "Monte Carlo runs (default: the scenario's, 30)")
      ->check(prenav::apps::positive_integer());
  app.add_option("--seed", seed, "ensemble seed (default: the scenario's)")
      ->check(prenav::apps::nonnegative_integer());
  app.add_option("--out", out, "output folder (default: sim_out/<scenario>)");
  app.add_option("--threads", threads, "runs in parallel (default: the CPU count)")
      ->check(prenav::apps::positive_integer());
  app.add_option("--shard", shard_text, "run only shard I of N (0 <= I < N): runs r, r % N == I");
  app.add_option("--merge", merge_dirs, "join the shard output folders into one summary")
      ->expected(1, -1);
  std::string dataset_dir;
  app.add_option("--write-dataset", dataset_dir,
                 "record one run (the first selected) as an ASL/EuRoC dataset in this folder");
  app.add_flag("--no-plots", no_plots, "skip the PNG plots");
  app.add_option("--plot-script", plot_script, "the matplotlib script that draws the plots");
  prenav::apps::VizCli viz_cli;
  prenav::apps::add_viz_options(app, viz_cli);
  if (const auto status = prenav::apps::parse_arguments(app, argc, argv)) {
    return *status;
  }
  const bool show = viz_cli.options.any();

  // ---- merge ------------------------------------------------------------------------------
  if (!merge_dirs.empty()) {
    if (!config.empty() || !shard_text.empty() || runs || seed || !dataset_dir.empty() || show) {
      fmt::print(stderr, "prenav_sim: --merge takes only shard folders (and --out)\n");
      return kBadInput;
    }
    try {
      std::vector<prenav::eval::RunResult> all;
      const json summary = prenav::eval::merge_shards(merge_dirs, &all);
      if (out.empty()) out = "sim_out/" + summary["scenario"].get<std::string>() + "_merged";
      fs::create_directories(fs::path(out) / "runs");
      for (const auto& r : all) {
        prenav::eval::write_run_csv(
            (fs::path(out) / "runs" / prenav::eval::run_file_name(r.run_index)).string(),
            summary["scenario"].get<std::string>(), r);
      }
      prenav::eval::write_json((fs::path(out) / "summary.json").string(), summary);
      print_summary(summary);
      if (!no_plots) make_plots(out, plot_script);
      fmt::print("merged {} shard folders into {}\n", merge_dirs.size(), out);
    } catch (const std::exception& e) {
      fmt::print(stderr, "prenav_sim: --merge: {}\n", e.what());
      return kBadInput;
    }
    return 0;
  }

  // ---- the scenario -----------------------------------------------------------------------
  if (config.empty()) {
    const auto found = find_default_scenario();
    if (!found) {
      std::string searched;
      for (const auto& d : prenav::apps::config_dirs()) {
        searched += (searched.empty() ? "" : ", ") + d;
      }
      fmt::print(stderr,
                 "prenav_sim: no CONFIG given and no scenarios/precontact_nav_realistic.yaml in "
                 "the config folders ({})\n",
                 searched.empty() ? "none found; set PRENAV_CONFIG_DIR" : searched);
      return kBadInput;
    }
    config = *found;
  }
  auto read = prenav::apps::read_config("prenav_sim", config, [&] {
    return prenav::sim::read_scenario(config, prenav::apps::config_dirs());
  });
  if (!read) return kBadInput;
  prenav::sim::Scenario scenario = std::move(*read);
  // A dataset is one run (README): --runs N > 1 with it would silently make one dataset of N.
  if (!dataset_dir.empty() && runs && *runs > 1) {
    fmt::print(stderr,
               "prenav_sim: --write-dataset records one run, --runs {} asks for {} (use --runs 1, "
               "or leave --runs out: the first run, or the --shard's first, is recorded)\n",
               *runs, *runs);
    return kBadInput;
  }
  if (runs) scenario.runs = *runs;
  if (seed) scenario.seed = static_cast<std::uint64_t>(*seed);
  if (show && scenario.sensor != prenav::sim::SensorKind::kImage) {
    fmt::print(stderr,
               "prenav_sim: --overlay and --mcap need an image scenario ({} has sensor "
               "type {})\n",
               config, scenario.sensor == prenav::sim::SensorKind::kNone ? "none" : "synthetic");
    return kBadInput;
  }

  std::vector<int> indices;
  prenav::eval::EnsembleInfo info = prenav::sim::ensemble_info(scenario);
  try {
    int shard = 0, shards = 1;
    if (!shard_text.empty()) {
      const auto slash = shard_text.find('/');
      std::size_t used1 = 0, used2 = 0;
      if (slash == std::string::npos) throw std::invalid_argument("no '/'");
      shard = std::stoi(shard_text.substr(0, slash), &used1);
      shards = std::stoi(shard_text.substr(slash + 1), &used2);
      if (used1 != slash || used2 != shard_text.size() - slash - 1)
        throw std::invalid_argument("junk");
      info.shard = shard_text;
    }
    indices = prenav::sim::shard_runs(scenario.runs, shard, shards);
  } catch (const std::exception&) {
    fmt::print(stderr, "prenav_sim: --shard: expected I/N with 0 <= I < N, got '{}'\n", shard_text);
    return kBadInput;
  }
  if (indices.empty()) {
    fmt::print(stderr, "prenav_sim: shard {} of {} runs holds no run\n", shard_text, scenario.runs);
    return kBadInput;
  }
  if (out.empty()) out = "sim_out/" + scenario.name;

  // ---- run ---------------------------------------------------------------------------------
  // llvmpipe's raster threads (unless the user chose LP_NUM_THREADS): the direct search draws
  // one small tile per iteration, fastest in the calling thread; the atlas searches' 13 tiles
  // use one raster thread per run thread when runs share the cores (Mesa would otherwise
  // start one per core for every thread's contexts and oversubscribe the CPU), else Mesa's.
  if (scenario.image.update.search == prenav::update::SearchKind::kDirect) {
    prenav::render::set_software_raster_threads(0);
  } else if (threads > 1) {
    prenav::render::set_software_raster_threads(1);
  }
  const auto t_start = std::chrono::steady_clock::now();
  // The output folders first: a path that cannot be made is a bad argument, said before any
  // run starts.
  for (const auto& [option, folder] :
       {std::pair<const char*, fs::path>{"--out", fs::path(out) / "runs"},
        {"--write-dataset", fs::path(dataset_dir)}}) {
    if (folder.empty()) continue;
    if (const auto why = prenav::apps::prepare_output_folder(option, folder)) {
      fmt::print(stderr, "prenav_sim: {}\n", *why);
      return kBadInput;
    }
  }
  if (show) {
    if (const auto why = prenav::apps::check_viz(viz_cli)) {
      fmt::print(stderr, "prenav_sim: {}\n", *why);
      return kBadInput;
    }
  }
  std::atomic<int> finished{0};
  try {
    if (dataset_dir.empty()) {
      fmt::print("prenav_sim: {} ({}), {} of {} runs, seed {}, {} thread(s) -> {}\n", scenario.name,
                 config, indices.size(), scenario.runs, scenario.seed, threads, out);
    } else {
      fmt::print(
          "prenav_sim: {} ({}), run {} (of the scenario's {}) recorded as a dataset in {}, "
          "seed {} -> {}\n",
          scenario.name, config, indices.front(), scenario.runs, dataset_dir, scenario.seed, out);
    }
    const prenav::sim::MonteCarlo mc(scenario);
    prenav::sim::ProgressBar bar(dataset_dir.empty() ? static_cast<int>(indices.size()) : 1);
    std::signal(SIGINT, prenav_apps_on_signal);
    std::signal(SIGTERM, prenav_apps_on_signal);
    const auto write_csv = [&](const prenav::eval::RunResult& r) {
      prenav::eval::write_run_csv(
          (fs::path(out) / "runs" / prenav::eval::run_file_name(r.run_index)).string(),
          scenario.name, r);
      ++finished;
      bar.tick();
    };
    std::vector<prenav::eval::RunResult> results;
    std::unique_ptr<prenav::viz::Visualiser> viz;
    if (!dataset_dir.empty()) {
      prenav::io::DatasetWriter writer(dataset_dir, prenav::sim::imu_sensor_info(scenario),
                                       prenav::sim::camera_sensor_info(scenario));
      if (show) {
        viz = watched_run(mc, indices.front(), viz_cli.options, &results, &writer);
      } else {
        results.push_back(mc.run(indices.front(), writer));
      }
      writer.close();
      write_csv(results.back());
      fmt::print("prenav_sim: run {} written as a dataset to {}\n", indices.front(), dataset_dir);
    } else if (show) {
      viz = watched_run(mc, indices.front(), viz_cli.options, &results);
      write_csv(results.back());
      const std::vector<int> rest(indices.begin() + 1, indices.end());
      if (!rest.empty()) {
        std::vector<prenav::eval::RunResult> more =
            mc.run_all(rest, threads, write_csv, &g_interrupted);
        for (auto& r : more) results.push_back(std::move(r));
      }
    } else {
      results = mc.run_all(indices, threads, write_csv, &g_interrupted);
    }
    bar.finish();
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    const bool interrupted = g_interrupted.load();
    json summary;
    if (!results.empty()) {
      summary = prenav::eval::summarize(info, results, wall_s);
    } else {
      summary = {{"scenario", info.scenario}, {"runs", 0}, {"wall_s", wall_s}};
    }
    if (interrupted) {
      summary["partial"] = true;
      summary["interrupted_by"] = signal_name();
      summary["runs_requested"] = indices.size();
    }
    // A sensor that never had one update applied: the figures are the free-inertial run's.
    const bool none_applied = scenario.sensor != prenav::sim::SensorKind::kNone &&
                              !results.empty() && summary.contains("updates") &&
                              summary["updates"].value("applied", 0) == 0;
    if (none_applied) summary["no_update_applied"] = true;
    prenav::eval::write_json((fs::path(out) / "summary.json").string(), summary);
    if (viz) {
      viz->finish();
      if (!viz_cli.options.overlay_dir.empty()) {
        fmt::print("prenav_sim: overlay of run {} ({} frames) in {}\n", indices.front(),
                   viz->overlay_frames(), viz->video_path());
      }
      if (!viz_cli.options.mcap_path.empty()) {
        if (!prenav::apps::write_mcap("prenav_sim", viz_cli,
                                      (fs::path(out) / "summary.json").string())) {
          return 1;
        }
        fmt::print("prenav_sim: MCAP of run {} written to {}\n", indices.front(),
                   viz_cli.options.mcap_path);
      }
    }
    if (interrupted) {
      fmt::print(stderr,
                 "\nprenav_sim: interrupted ({}): {} of {} runs finished; their CSVs and a partial "
                 "summary are in {}\n",
                 summary["interrupted_by"].get<std::string>(), results.size(), indices.size(), out);
      if (!results.empty()) print_summary(summary);
      return 128 + (g_signal != 0 ? static_cast<int>(g_signal) : SIGINT);
    }
    print_summary(summary);
    if (none_applied) {
      fmt::print(stderr,
                 "\nprenav_sim: NO UPDATE WAS APPLIED in any of the {} runs: the {} sensor's "
                 "every measurement was refused, so every figure above is the unaided inertial "
                 "solution, not the estimator's (see the update counts)\n",
                 results.size(),
                 scenario.sensor == prenav::sim::SensorKind::kImage ? "image" : "synthetic");
      if (!no_plots) make_plots(out, plot_script);
      return kNoUpdateApplied;
    }
  } catch (const prenav::io::ConfigError& e) {
    // A model sidecar is read when the ensemble starts.
    fmt::print(stderr, "\nprenav_sim: {}\n", e.what());
    return kBadInput;
  } catch (const std::exception& e) {
    if (finished > 0) {
      fmt::print(stderr, "\nprenav_sim: {} ({} finished run(s) are kept in {}/runs)\n", e.what(),
                 finished.load(), out);
    } else {
      fmt::print(stderr, "\nprenav_sim: {} (no run had finished)\n", e.what());
    }
    return 1;
  }
  if (!no_plots) make_plots(out, plot_script);
  return 0;
}
