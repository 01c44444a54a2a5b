// prenav_replay: run the relative-navigation estimator over a recorded (or simulated) dataset in
// the ASL/EuRoC layout (include/prenav/io/dataset.hpp).
//
//   prenav_replay DATASET --config CONFIG.yaml [--out DIR] [--realtime] [--speed X]
//                 [--image-delay S] [--bad-input fail|skip] [--no-plots]
//                 [--overlay DIR [--overlay-png] [--overlay-fps F]] [--mcap FILE]
//
// Writes DIR/estimate_tum.txt (the tanker's pose relative to the receiver body, TUM format,
// one line per logged epoch, flushed into its temporary as it goes and renamed into place when
// the replay ends or stops; with --realtime the live estimates go to
// DIR/estimate_realtime_tum.txt and estimate_tum.txt holds them with every delayed measurement
// applied), DIR/runs/run_0000.csv (the simulator's
// per-step CSV) and DIR/summary.json; with ground truth also DIR/truth_tum.txt, the simulator's
// error summary and its plots (scripts/plot_sim.py). Every output goes to a temporary and is
// renamed into place (io::AtomicFile), and none is opened before the --out folder, the config,
// the dataset and the model have been checked: a failure leaves the previous files whole.
// Exit status: 0 done, 2 bad arguments (an --out that cannot be made or written: before any
// work), a bad configuration or bad data under the fail policy (the message names file:line;
// results of the data before it are written), 1 any other failure, 128 + the signal after
// SIGINT or SIGTERM (130, 143): the rows computed until then are written, the summary marked
// "partial": true.
// --overlay DIR and --mcap FILE (offline replays only) show what the image update saw and did
// with each frame (viz/visualiser.hpp); they change no estimate.
#include <prenav/eval/run_log.hpp>
#include <prenav/eval/summary.hpp>
#include <prenav/io/atomic_file.hpp>
#include <prenav/io/config.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/io/tum.hpp>
#include <prenav/nav/outputs.hpp>
#include <prenav/render/egl_context.hpp>
#include <prenav/render/model.hpp>
#include <prenav/replay/replay.hpp>
#include <prenav/sim/scenario.hpp>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "cli.hpp"
#include "viz_cli.hpp"
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The TUM files' first line: what their poses are (trajectory tools assume a body's pose in a
// world frame, which these are not).
const char* const kTumFrames =
    "tanker body L relative to receiver body W, in W axes (x fwd, y right, z down): t = p_LW_W "
    "[m], q = C_L_W (L to W); NOT the receiver's own pose";

using prenav::apps::BadArgument;
using prenav::apps::kBadInput;

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(pos);
  const std::size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
}

int nc_width(const prenav::replay::ReplayConfig& c) {
  return c.navigator.image.renderer.camera.width;
}
int nc_height(const prenav::replay::ReplayConfig& c) {
  return c.navigator.image.renderer.camera.height;
}

json number_or_null(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

// A stream file written line by line and flushed into its temporary (io::AtomicFile), put in
// place by commit(): a replay that stops commits what it wrote; a failed write leaves the old
// file.
class LineFile {
 public:
  LineFile(const std::string& path, const char* option, const std::string& header) {
    try {
      f_ = std::make_unique<prenav::io::AtomicFile>(path);
    } catch (const std::exception& e) {
      throw BadArgument(std::string(option) + ": " + e.what());
    }
    line(header);
  }
  void line(const std::string& s) {
    f_->write(s + "\n");
    f_->flush();
  }
  void commit() { f_->commit(); }

 private:
  std::unique_ptr<prenav::io::AtomicFile> f_;
};

using prenav::apps::g_interrupted;
using prenav::apps::g_signal;
using prenav::apps::signal_name;

// Everything the replay knows, written whether it finished or stopped at bad data.
// How many images ended in each status (rows without an image, "none", are left out).
std::map<std::string, int> status_counts(const prenav::replay::ReplayResult& r) {
  std::map<std::string, int> n;
  for (const prenav::eval::RunSample& x : r.run.samples) {
    if (x.status != prenav::nav::FrameOutcome::kNone) ++n[prenav::nav::outcome_name(x.status)];
  }
  return n;
}

void write_results(const fs::path& out, const prenav::replay::ReplayConfig& config,
                   const prenav::io::Dataset& data, const prenav::replay::ReplayResult& r,
                   double wall_s, bool realtime, const std::string& stopped) {
  // Every file here is written to a temporary and renamed (io::AtomicFile).
  prenav::eval::write_run_csv((out / "runs" / prenav::eval::run_file_name(0)).string(), config.name,
                              r.run);
  if (realtime) {
    // The estimates once the delayed measurements are in (the live ones went to
    // estimate_realtime_tum.txt as they were made).
    prenav::io::TumWriter tum((out / "estimate_tum.txt").string(), kTumFrames);
    for (std::size_t k = 0; k < r.estimates.size(); ++k) {
      tum.write(r.row_t_ns[k], r.estimates[k].p_LW_W_m, r.estimates[k].C_L_W);
    }
    tum.commit();
  }
  json j;
  prenav::eval::RunResult with_truth;
  for (std::size_t k = 0; k < r.run.samples.size(); ++k) {
    if (r.row_has_truth[k]) with_truth.samples.push_back(r.run.samples[k]);
  }
  if (!with_truth.samples.empty()) {
    j = prenav::eval::summarize(prenav::replay::replay_info(config, data), {with_truth}, wall_s);
  } else {
    j = json::object();
    j["scenario"] = config.name;
    j["wall_s"] = wall_s;
  }
  json issues = json::array();
  std::map<std::string, int> by_kind;
  for (const prenav::io::DataIssue& i : r.skipped) {
    ++by_kind[i.kind];
    if (issues.size() < 100) issues.push_back(i.text());
  }
  json kinds = json::object();
  for (const auto& [k, n] : by_kind) kinds[k] = n;
  // The outcome of every image (accepted "ok", gated, occluded, repeated_frame, no_target,
  // ...), with or without ground truth at its row.
  json statuses = json::object();
  for (const auto& [st, n] : status_counts(r)) statuses[st] = n;
  j["replay"] = {{"dataset", data.root},
                 {"realtime", realtime},
                 {"bad_input_policy", prenav::io::policy_name(config.data.policy)},
                 {"rows", r.run.samples.size()},
                 {"images", r.images},
                 {"updates_applied", r.updates_applied},
                 {"update_status", statuses},
                 {"delayed_updates", r.delayed_updates},
                 {"max_repropagated_samples", r.max_repropagated_samples},
                 {"frames_waited", r.waited},
                 {"frames_dropped_busy", r.dropped_busy},
                 {"skipped", r.skipped.size()},
                 {"skipped_by_kind", kinds},
                 {"skipped_first", issues},
                 {"image_to_estimate_latency_ms",
                  {{"median", number_or_null(quantile(r.latency_ms, 0.5))},
                   {"p95", number_or_null(quantile(r.latency_ms, 0.95))},
                   {"max", number_or_null(quantile(r.latency_ms, 1.0))}}},
                 {"stopped_at", stopped.empty() ? json(nullptr) : json(stopped)}};
  if (r.interrupted) {
    j["partial"] = true;
    j["interrupted_by"] = signal_name();
  }
  prenav::eval::write_json((out / "summary.json").string(), j);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Replay a recorded or simulated dataset (ASL/EuRoC layout) through the "
      "relative-navigation estimator. The TUM files (estimate_tum.txt, truth_tum.txt) hold the "
      "tanker's pose relative to the receiver body, in receiver body axes (x forward, y right, "
      "z down; metres): not the receiver's own pose"};
  std::string dataset_dir, config_path, out, policy;
  bool realtime = false, no_plots = false;
  std::optional<double> speed, image_delay;
  std::string plot_script = std::string(PRENAV_SOURCE_DIR) + "/scripts/plot_sim.py";
  app.add_option("dataset", dataset_dir, "dataset folder (imu0/, cam0/, ...)")->required();
  app.add_option("--config", config_path, "replay or scenario YAML")->required();
  app.add_option("--out", out, "output folder (default: replay_out/<dataset folder name>)");
  app.add_flag("--realtime", realtime,
               "pace at sensor time, image update on its own thread, delayed measurements");
  app.add_option("--speed", speed, "--realtime: sensor seconds per wall second (default 1)")
      ->check(prenav::apps::positive_number());
  app.add_option("--image-delay", image_delay,
                 "--realtime: artificial image-processing delay, seconds")
      ->check(prenav::apps::nonnegative_number());
  app.add_option("--bad-input", policy, "fail (default: the config's) or skip")
      ->check(CLI::IsMember({"fail", "skip"}));
  std::string mavlink_path, ros_path, subject_name = "tanker";
  app.add_option("--mavlink-odometry", mavlink_path,
                 "also write the live solution as MAVLink ODOMETRY (#331) fields, one CSV line "
                 "per logged epoch");
  app.add_option("--ros-pose", ros_path,
                 "also write it as ROS geometry_msgs/PoseWithCovarianceStamped fields (REP 103 "
                 "FLU axes), one CSV line per logged epoch");
  app.add_option("--odometry-subject", subject_name,
                 "tanker: the tanker's pose relative to the receiver (default); receiver: the "
                 "receiver's pose in the tanker's body frame")
      ->check(CLI::IsMember({"tanker", "receiver"}));
  app.add_flag("--no-plots", no_plots, "skip the PNG plots");
  app.add_option("--plot-script", plot_script, "the matplotlib script that draws the plots");
  prenav::apps::VizCli viz_cli;
  prenav::apps::add_viz_options(app, viz_cli);
  if (const auto status = prenav::apps::parse_arguments(app, argc, argv)) {
    return *status;
  }
  const bool show = viz_cli.options.any();
  if (show && realtime) {
    // A frame's outcome is known when its row is logged only offline.
    fmt::print(stderr,
               "prenav_replay: --overlay and --mcap need the offline replay (no "
               "--realtime)\n");
    return kBadInput;
  }

  auto read = prenav::apps::read_config("prenav_replay", config_path, [&] {
    // A simulator scenario replays with the configuration that recorded it.
    if (prenav::io::ConfigNode::load_file(config_path).has("scenario")) {
      return prenav::sim::replay_config_of(
          prenav::sim::read_scenario(config_path, prenav::apps::config_dirs()));
    }
    return prenav::replay::read_replay_config(config_path, prenav::apps::config_dirs());
  });
  if (!read) return kBadInput;
  prenav::replay::ReplayConfig config = std::move(*read);
  config.realtime = realtime;
  if (speed) config.speed = *speed;
  if (image_delay) config.image_delay_s = *image_delay;
  if (!policy.empty()) config.data.policy = prenav::io::policy_from_name(policy);

  prenav::io::Dataset data;
  try {
    data = prenav::io::load_dataset(dataset_dir, config.data);
  } catch (const prenav::io::DatasetError& e) {
    fmt::print(stderr, "prenav_replay: {}\n", e.what());
    return kBadInput;
  }
  if (config.name == "replay")
    config.name = fs::path(dataset_dir).lexically_normal().filename().string();
  if (out.empty()) out = "replay_out/" + config.name;
  for (const prenav::io::DataIssue& i : data.skipped) {
    fmt::print(stderr, "prenav_replay: skipped: {}\n", i.text());
  }

  // The output folder before any work: one that cannot be made or written is a bad argument.
  if (const auto why = prenav::apps::prepare_output_folder("--out", fs::path(out) / "runs")) {
    fmt::print(stderr, "prenav_replay: {}\n", *why);
    return kBadInput;
  }
  if (show) {
    if (const auto why = prenav::apps::check_viz(viz_cli)) {
      fmt::print(stderr, "prenav_replay: {}\n", *why);
      return kBadInput;
    }
  }

  // The direct search draws one small tile per iteration: fastest rasterised in the calling
  // thread (render::set_software_raster_threads; the user's LP_NUM_THREADS wins).
  if (config.navigator.has_image &&
      config.navigator.image.update.search == prenav::update::SearchKind::kDirect) {
    prenav::render::set_software_raster_threads(0);
  }
  const auto t_start = std::chrono::steady_clock::now();
  const auto wall = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  };
  std::unique_ptr<prenav::replay::ReplayEngine> engine;
  // The streams, each in a temporary until committed: a failure before any result (a model
  // that cannot load, a stream path that cannot be written) leaves the previous files whole.
  std::unique_ptr<prenav::io::TumWriter> tum;
  std::unique_ptr<LineFile> mavlink, ros;
  // The display (--overlay, --mcap): the image update's records of each frame.
  std::shared_ptr<prenav::viz::FrameRecords> records;
  std::unique_ptr<prenav::viz::Visualiser> viz;
  if (show) records = std::make_shared<prenav::viz::FrameRecords>();
  const auto commit_streams = [&] {
    if (tum) tum->commit();
    if (mavlink) mavlink->commit();
    if (ros) ros->commit();
  };
  try {
    // What can fail early first (the model and its sidecar: the engine loads them), then the
    // outputs.
    prenav::replay::ReplayEngine::FactoryWrapper wrap;
    if (show) {
      wrap = [records](prenav::nav::MeasurerFactory f) {
        return prenav::viz::recording_factory(std::move(f), records);
      };
    }
    engine = std::make_unique<prenav::replay::ReplayEngine>(config, data,
                                                            prenav::nav::MeasurerFactory{}, wrap);
    if (show) {
      const prenav::nav::NavigatorConfig& nc = engine->config().navigator;
      if (!nc.has_image) {
        throw BadArgument(
            "--overlay/--mcap: the configuration has no image update (no model to "
            "draw, or the dataset has no camera)");
      }
      viz = std::make_unique<prenav::viz::Visualiser>(
          viz_cli.options, records, prenav::render::load_model(nc.image.model_path),
          nc.image.renderer, nc.filter.camera, config.name, "estimate");
    }
    if (!mavlink_path.empty()) {
      mavlink = std::make_unique<LineFile>(mavlink_path, "--mavlink-odometry",
                                           prenav::nav::csv_header(prenav::nav::MavlinkOdometry{}));
    }
    if (!ros_path.empty()) {
      ros = std::make_unique<LineFile>(
          ros_path, "--ros-pose",
          prenav::nav::csv_header(prenav::nav::RosPoseWithCovarianceStamped{}));
    }
    tum = std::make_unique<prenav::io::TumWriter>(
        (fs::path(out) / (realtime ? "estimate_realtime_tum.txt" : "estimate_tum.txt")).string(),
        kTumFrames);
    if (data.has_truth()) {
      prenav::io::TumWriter truth_tum((fs::path(out) / "truth_tum.txt").string(), kTumFrames);
      for (const prenav::io::TruthRecord& t : data.truth) {
        const prenav::filter::RelativeNavSolution s = prenav::replay::truth_solution(t);
        truth_tum.write(t.t_ns, s.p_LW_W_m, s.C_L_W);
      }
      truth_tum.commit();
    }
    fmt::print("prenav_replay: {} ({} IMU samples, {} images{}){} -> {}\n", dataset_dir,
               data.imu_records.size(), data.images.size(),
               data.has_truth() ? ", ground truth" : "", realtime ? " in real time" : "", out);
    std::fflush(stdout);
    const prenav::nav::OdometrySubject subject =
        subject_name == "receiver" ? prenav::nav::OdometrySubject::kReceiverFromTanker
                                   : prenav::nav::OdometrySubject::kTankerFromReceiver;
    std::signal(SIGINT, prenav_apps_on_signal);
    std::signal(SIGTERM, prenav_apps_on_signal);
    // The display's cursors into the truth and the images (rows come in time order).
    std::size_t next_truth = 0, next_image = 0;
    std::optional<std::int64_t> t0_ns;
    const auto show_row = [&](const prenav::eval::RunSample& row, std::int64_t t_ns,
                              const prenav::nav::Solution& est) {
      if (!t0_ns) t0_ns = t_ns;
      while (next_truth < data.truth.size() && data.truth[next_truth].t_ns < t_ns) ++next_truth;
      while (next_image < data.images.size() && data.images[next_image].t_ns < t_ns) ++next_image;
      std::optional<prenav::filter::RelativeNavSolution> truth;
      if (next_truth < data.truth.size() && data.truth[next_truth].t_ns == t_ns) {
        truth = prenav::replay::truth_solution(data.truth[next_truth]);
      }
      // The receiver's pose as the estimator has it (its INS, corrected by the filter).
      const prenav::ins::NavState receiver = engine->navigator()->filter().nominal().wing;
      prenav::viz::VizRow v;
      v.t_ns = t_ns;
      v.t_s = prenav::io::to_s(t_ns - *t0_ns);
      v.frame_t_s = prenav::io::to_s(t_ns);
      v.sample = &row;
      v.estimate = &est;
      v.truth = truth ? &*truth : nullptr;
      v.receiver = &receiver;
      if (row.status != prenav::nav::FrameOutcome::kNone && next_image < data.images.size() &&
          data.images[next_image].t_ns == t_ns) {
        prenav::io::DataIssue issue;
        v.pixels = prenav::io::read_image(
            data.images[next_image], data.root + "/cam0/data.csv",
            cv::Size(nc_width(engine->config()), nc_height(engine->config())), &issue);
      }
      viz->row(v);
    };
    const prenav::replay::ReplayResult r = engine->run(
        [&](const prenav::eval::RunSample& row, std::int64_t t_ns,
            const prenav::nav::Solution& est) {
          if (viz) show_row(row, t_ns, est);
          tum->write(t_ns, est.relative.p_LW_W_m, est.relative.C_L_W);
          if (mavlink) {
            mavlink->line(prenav::nav::csv_line(
                prenav::nav::to_mavlink_odometry(est, subject, prenav::nav::ParentAxes::kBodyFrd,
                                                 engine->config().navigator.vision_timeout_s)));
          }
          if (ros) ros->line(prenav::nav::csv_line(prenav::nav::to_ros_pose(est, subject)));
        },
        &g_interrupted);
    for (std::size_t k = data.skipped.size(); k < r.skipped.size(); ++k) {
      fmt::print(stderr, "prenav_replay: skipped: {}\n", r.skipped[k].text());
    }
    commit_streams();
    write_results(out, engine->config(), data, r, wall(), realtime, "");
    if (viz) {
      viz->finish();
      if (!viz_cli.options.overlay_dir.empty()) {
        fmt::print("prenav_replay: overlay of {} frames in {}\n", viz->overlay_frames(),
                   viz->video_path());
      }
      if (!viz_cli.options.mcap_path.empty()) {
        if (!prenav::apps::write_mcap("prenav_replay", viz_cli,
                                      (fs::path(out) / "summary.json").string())) {
          return 1;
        }
        fmt::print("prenav_replay: MCAP written to {}\n", viz_cli.options.mcap_path);
      }
    }
    fmt::print("prenav_replay: {} rows, {} of {} images applied, {} bad records skipped\n",
               r.run.samples.size(), r.updates_applied, r.images, r.skipped.size());
    std::string outcomes;
    for (const auto& [st, n] : status_counts(r)) {
      outcomes += fmt::format("{}{} {}", outcomes.empty() ? "" : ", ", st, n);
    }
    if (!outcomes.empty()) fmt::print("prenav_replay: image outcomes: {}\n", outcomes);
    if (r.interrupted || g_interrupted.load()) {
      fmt::print(stderr,
                 "prenav_replay: interrupted ({}){}: the {} rows computed, their estimates and a "
                 "summary are in {}\n",
                 signal_name(), r.interrupted ? " before the dataset's end" : "",
                 r.run.samples.size(), out);
      return 128 + (g_signal != 0 ? static_cast<int>(g_signal) : SIGINT);
    }
  } catch (const prenav::io::DatasetError& e) {
    fmt::print(stderr, "prenav_replay: {}\n", e.what());
    if (engine && tum) {
      try {
        commit_streams();
        write_results(out, engine->config(), data, engine->partial(), wall(), realtime, e.what());
        fmt::print(stderr, "prenav_replay: the results before it are in {}\n", out);
      } catch (const std::exception& w) {
        fmt::print(stderr, "prenav_replay: {}\n", w.what());
      }
    }
    return kBadInput;
  } catch (const prenav::apps::BadArgument& e) {
    fmt::print(stderr, "prenav_replay: {}\n", e.what());
    return kBadInput;
  } catch (const prenav::io::ConfigError& e) {
    fmt::print(stderr, "prenav_replay: {}\n", e.what());  // a model sidecar
    return kBadInput;
  } catch (const std::exception& e) {
    fmt::print(stderr, "prenav_replay: {}\n", e.what());
    // A failure while replaying (a stream that cannot be written, say): the rows before it
    // are kept where they can be (a stream whose write failed was discarded whole).
    if (engine && tum && !engine->partial().run.samples.empty()) {
      const auto keep = [](auto& stream) {
        try {
          if (stream) stream->commit();
        } catch (const std::exception&) {
          // the stream that failed (discarded whole), or said with the failure above
        }
      };
      keep(tum);
      keep(mavlink);
      keep(ros);
      try {
        write_results(out, engine->config(), data, engine->partial(), wall(), realtime, e.what());
        fmt::print(stderr, "prenav_replay: the results before it are in {}\n", out);
      } catch (const std::exception& w) {
        fmt::print(stderr, "prenav_replay: {}\n", w.what());
      }
    }
    return 1;
  }
  if (!no_plots && data.has_truth()) {
    if (!fs::exists(plot_script)) {
      fmt::print(stderr, "prenav_replay: no plot script at {}; plots skipped\n", plot_script);
    } else {
      const std::string cmd =
          "/usr/bin/python3 " + shell_quote(plot_script) + " " + shell_quote(out);
      if (std::system(cmd.c_str()) != 0) {
        fmt::print(stderr, "prenav_replay: plotting failed ({}); the CSV and JSON results stand\n",
                   cmd);
      }
    }
  }
  return 0;
}
