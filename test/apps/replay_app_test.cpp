// prenav_replay as a user runs it (issue 7): outputs of a replay with ground truth (TUM, the
// sim's CSV and summary), exit statuses and messages for bad arguments, a bad config and bad
// data under both policies, and the results before bad data kept. IMU-only datasets, so it
// takes a second.
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/filter/state.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/io/dataset_writer.hpp>
#include <prenav/sim/scenario.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "apps/app_runner.hpp"
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <utility>
#include <vector>

namespace {

namespace fs = std::filesystem;
using namespace prenav;
const fs::path kWork = prenav::testing::app_work_dir("prenav_replay_app");
const std::string kScenario =
    std::string(PRENAV_SOURCE_DIR) + "/config/scenarios/precontact_nav.yaml";

using Result = prenav::testing::AppResult;

Result run(const std::string& args) {
  return prenav::testing::run_app("prenav_replay", args, kWork);
}

std::vector<std::string> lines_of(const fs::path& p) {
  std::ifstream f(p);
  std::vector<std::string> v;
  for (std::string l; std::getline(f, l);) v.push_back(l);
  return v;
}

io::BodyState body(const dynamics::BodyTruth& b) {
  io::BodyState s;
  s.nav = b.nav_state();
  return s;
}

// 2 s of ideal IMU at 100 Hz behind the tanker, truth at t0 and every 0.5 s, no camera (with
// `camera`: the scenario's camera, and no frame).
fs::path dataset(const std::string& name, bool camera = false) {
  const fs::path dir = kWork / name;
  fs::remove_all(dir);
  const sim::Scenario s =
      sim::read_scenario(kScenario, {std::string(PRENAV_SOURCE_DIR) + "/config"});
  auto lead = std::make_shared<dynamics::LevelFlight>(s.trajectory);
  const dynamics::Formation wing(lead, s.formation.geometry, s.formation.schedule);
  io::ImuSensorInfo imu;
  imu.rate_hz = 100.0;
  io::DatasetWriter w(dir.string(), imu,
                      camera ? sim::camera_sensor_info(s) : std::optional<io::CameraSensorInfo>());
  const double t0 = s.trajectory.t0_s;
  filter::NominalState x0 = filter::nominal_from(wing.at(t0).nav_state(), lead->at(t0).nav_state());
  x0.lead.t_s = t0;
  w.write_initial_state(x0);
  w.write_truth(t0, body(wing.at(t0)), body(lead->at(t0)));
  for (int i = 1; i <= 200; ++i) {
    const double t = t0 + i * 0.01;
    w.write_imu(dynamics::ideal_imu(wing, t, 0.01));
    if (i % 50 == 0) w.write_truth(t, body(wing.at(t)), body(lead->at(t)));
  }
  return dir;
}

nlohmann::json summary(const fs::path& out) {
  std::ifstream f(out / "summary.json");
  return nlohmann::json::parse(f);
}

TEST(PrenavReplayApp, ReplaysADatasetWithTruthIntoTumCsvAndSummary) {
  const fs::path d = dataset("good");
  const fs::path out = kWork / "good_out";
  fs::remove_all(out);
  const Result r =
      run(d.string() + " --config " + kScenario + " --out " + out.string() + " --no-plots");
  ASSERT_EQ(r.status, 0) << r.output;
  // One TUM line per logged epoch (t0 and the 4 truth epochs) after the two comment lines
  // (issue 14: the first names the frames - these are not the receiver's own poses); the
  // receiver sits behind and below the tanker: the tanker is ahead (x > 0) and above (z < 0).
  const std::vector<std::string> tum = lines_of(out / "estimate_tum.txt");
  ASSERT_EQ(tum.size(), 7u) << r.output;
  EXPECT_NE(tum[0].find("tanker body L relative to receiver body W"), std::string::npos) << tum[0];
  EXPECT_NE(tum[0].find("NOT the receiver's own pose"), std::string::npos) << tum[0];
  EXPECT_EQ(tum[1], "# timestamp tx ty tz qx qy qz qw");
  std::istringstream l(tum[2]);
  double t, x, y, z, qx, qy, qz, qw;
  ASSERT_TRUE(l >> t >> x >> y >> z >> qx >> qy >> qz >> qw) << tum[2];
  EXPECT_GT(x, 0.0);
  EXPECT_LT(z, 0.0);
  EXPECT_NEAR(qx * qx + qy * qy + qz * qz + qw * qw, 1.0, 1e-12);
  EXPECT_EQ(lines_of(out / "truth_tum.txt").size(), 7u);
  EXPECT_EQ(lines_of(out / "runs" / "run_0000.csv").size(), 7u);  // comment, header, 5 rows
  const nlohmann::json j = summary(out);
  EXPECT_EQ(j["replay"]["rows"].get<int>(), 5);
  EXPECT_EQ(j["replay"]["skipped"].get<int>(), 0);
  EXPECT_TRUE(j["replay"]["stopped_at"].is_null());
  EXPECT_TRUE(j.contains("position_error_m")) << j.dump(1);  // the sim's error summary
}

TEST(PrenavReplayApp, WritesTheMavlinkAndRosStreamsOneLinePerEpoch) {
  const fs::path d = dataset("streams");
  const fs::path out = kWork / "streams_out";
  fs::remove_all(out);
  fs::create_directories(out);
  const Result r = run(d.string() + " --config " + kScenario + " --out " + out.string() +
                       " --no-plots --mavlink-odometry " + (out / "odometry.csv").string() +
                       " --ros-pose " + (out / "pose.csv").string());
  ASSERT_EQ(r.status, 0) << r.output;
  const std::vector<std::string> mav = lines_of(out / "odometry.csv");
  const std::vector<std::string> ros = lines_of(out / "pose.csv");
  ASSERT_EQ(mav.size(), 6u);  // a header and the 5 logged epochs, as estimate_tum.txt
  ASSERT_EQ(ros.size(), 6u);
  EXPECT_EQ(mav[0].substr(0, 29), "time_usec,frame_id,child_fram");
  // frame_id MAV_FRAME_BODY_FRD (12); the tanker ahead: x > 0; q_w of a near-identity
  // relative attitude near 1; the ROS frames and the tanker above in FLU: z > 0.
  std::vector<double> f;
  std::istringstream in(mav[1]);
  for (std::string c; std::getline(in, c, ',');) f.push_back(std::stod(c));
  ASSERT_EQ(f.size(), 16u + 42u + 3u);
  EXPECT_EQ(f[1], 12.0);
  EXPECT_GT(f[3], 0.0);
  EXPECT_NEAR(f[6], 1.0, 1e-3);
  // Issue 21 M1: every field a number (the angular speeds 0, not NaN; the velocity covariance
  // all finite, its only "unknown" being a NaN first element), estimator MAV_ESTIMATOR_TYPE_VIO.
  for (std::size_t k = 0; k < f.size(); ++k) EXPECT_TRUE(std::isfinite(f[k])) << "field " << k;
  EXPECT_EQ(f[13], 0.0);  // rollspeed
  EXPECT_EQ(f[59], 3.0);  // estimator_type
  // Issue 21 M2: PoseWithCovarianceStamped: the header's stamp and frame_id, no child frame.
  EXPECT_EQ(ros[0].substr(0, 33), "stamp_sec,stamp_nanosec,frame_id,");
  EXPECT_EQ(ros[0].find("child"), std::string::npos);
  // The epochs 0.5 s apart: the stamps say so, in whole seconds and nanoseconds.
  std::vector<long long> stamp_ns;
  for (std::size_t k = 1; k <= 2; ++k) {
    std::istringstream rin(ros[k]);
    std::string sec, nanosec, frame;
    std::getline(rin, sec, ',');
    std::getline(rin, nanosec, ',');
    std::getline(rin, frame, ',');
    EXPECT_GE(std::stoll(nanosec), 0) << ros[k];
    EXPECT_LT(std::stoll(nanosec), 1000000000LL) << ros[k];
    EXPECT_EQ(frame, "receiver_flu") << ros[k];
    stamp_ns.push_back(std::stoll(sec) * 1000000000LL + std::stoll(nanosec));
  }
  EXPECT_EQ(stamp_ns[1] - stamp_ns[0], 500000000LL) << ros[1] << "\n" << ros[2];
  // A stream path that cannot be written is a bad argument, named.
  const Result bad = run(d.string() + " --config " + kScenario + " --out " + out.string() +
                         " --no-plots --ros-pose /sys/nope/pose.csv");
  EXPECT_EQ(bad.status, 2) << bad.output;
  EXPECT_NE(bad.output.find("--ros-pose"), std::string::npos) << bad.output;
}

TEST(PrenavReplayApp, BadArgumentsAndBadConfigExitTwoWithOneMessage) {
  const fs::path d = dataset("args");
  Result r = run("--config " + kScenario);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("dataset"), std::string::npos) << r.output;
  r = run(d.string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("--config"), std::string::npos) << r.output;
  r = run(d.string() + " --config " + kScenario + " --speed -1");
  EXPECT_EQ(r.status, 2) << r.output;
  // Issue 14: what is allowed, not CLI11's range with a 309-digit bound.
  EXPECT_NE(r.output.find("prenav_replay: --speed: must be a finite number > 0, got '-1'"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(r.output.find("1797"), std::string::npos) << r.output;
  r = run((kWork / "no_such_dataset").string() + " --config " + kScenario);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("no such dataset folder"), std::string::npos) << r.output;
  // A config with a typo: file:line: key, and a suggestion.
  const fs::path bad = kWork / "bad_replay.yaml";
  std::ofstream(bad) << "replay:\n  bad_inptu: skip\nfilter:\n  imu_preset: h764g\n";
  r = run(d.string() + " --config " + bad.string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("bad_replay.yaml:2"), std::string::npos) << r.output;
}

TEST(PrenavReplayApp, BadDataFailsWithFileAndLineKeepingEarlierResultsOrIsSkipped) {
  const fs::path d = dataset("bad");
  std::vector<std::string> lines = lines_of(d / "imu0/data.csv");
  lines[120] = lines[120].substr(0, lines[120].find(',')) + ",inf,0,0,0,0,-9.8";  // line 121
  {
    std::ofstream f(d / "imu0/data.csv");
    for (const std::string& l : lines) f << l << "\n";
  }
  const fs::path out = kWork / "bad_out";
  fs::remove_all(out);
  Result r = run(d.string() + " --config " + kScenario + " --out " + out.string() + " --no-plots");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("imu0/data.csv:121: "), std::string::npos) << r.output;
  // The epochs before it (t0, 0.5 s, 1.0 s) were replayed and written (after 2 comment lines).
  EXPECT_EQ(lines_of(out / "estimate_tum.txt").size(), 5u);
  EXPECT_EQ(lines_of(out / "runs" / "run_0000.csv").size(), 5u);
  EXPECT_FALSE(summary(out)["replay"]["stopped_at"].is_null());

  fs::remove_all(out);
  r = run(d.string() + " --config " + kScenario + " --out " + out.string() +
          " --no-plots --bad-input skip");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("skipped: " + (d / "imu0/data.csv").string() + ":121: "),
            std::string::npos)
      << r.output;
  const nlohmann::json j = summary(out);
  EXPECT_EQ(j["replay"]["rows"].get<int>(), 5);
  EXPECT_EQ(j["replay"]["skipped"].get<int>(), 2);  // the Inf sample and the gap it leaves
  EXPECT_EQ(j["replay"]["skipped_by_kind"]["non_finite"].get<int>(), 1);
}

// The per-step CSV of a run folder: the rows' numbers and statuses.
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};
Csv read_csv(const fs::path& p) {
  Csv c;
  for (const std::string& l : lines_of(p)) {
    if (l.empty() || l[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream in(l);
    for (std::string x; std::getline(in, x, ',');) f.push_back(x);
    (c.header.empty() ? c.header : c.rows.emplace_back()) = f;
  }
  return c;
}

TEST(PrenavReplayApp, SimWriteDatasetThenReplayReproducesTheSimulatedRun) {
  // A 3 s, one-run copy of the default image scenario.
  std::ifstream in(kScenario);
  std::string t(std::istreambuf_iterator<char>(in), {});
  for (const auto& [a, b] :
       {std::pair<std::string, std::string>{"duration_s: 60", "duration_s: 3"},
        {"runs: 30", "runs: 1"},
        {"../../assets/kc135r.yaml", std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml"}}) {
    const auto p = t.find(a);
    ASSERT_NE(p, std::string::npos) << a;
    t.replace(p, a.size(), b);
  }
  fs::create_directories(kWork);
  const fs::path scenario = kWork / "short_image.yaml";
  std::ofstream(scenario) << t;
  const fs::path data = kWork / "sim_dataset", sim_out = kWork / "sim_out",
                 rep_out = kWork / "rep_out";
  for (const fs::path& p : {data, sim_out, rep_out}) fs::remove_all(p);
  const std::string sim = (fs::path(PRENAV_BINARY_DIR) / "apps" / "prenav_sim").string();
  const int raw = std::system((sim + " " + scenario.string() + " --write-dataset " + data.string() +
                               " --out " + sim_out.string() + " --no-plots > " +
                               (kWork / "sim_output.txt").string() + " 2>&1")
                                  .c_str());
  ASSERT_TRUE(WIFEXITED(raw) && WEXITSTATUS(raw) == 0) << lines_of(kWork / "sim_output.txt").back();
  const Result r = run(data.string() + " --config " + scenario.string() + " --out " +
                       rep_out.string() + " --no-plots");
  ASSERT_EQ(r.status, 0) << r.output;

  const Csv a = read_csv(sim_out / "runs" / "run_0000.csv");
  const Csv b = read_csv(rep_out / "runs" / "run_0000.csv");
  ASSERT_EQ(a.header, b.header);
  ASSERT_EQ(a.rows.size(), 4u);  // t0 and three 1 Hz image epochs
  ASSERT_EQ(b.rows.size(), a.rows.size());
  int compared = 0;
  for (std::size_t k = 0; k < a.rows.size(); ++k) {
    for (std::size_t c = 0; c < a.header.size(); ++c) {
      const std::string& h = a.header[c];
      // Measured wall times differ; the status of a frame is the same, the fault column is the
      // sim's alone.
      if (h == "latency_ms" || h == "fault") continue;
      // The measurement's error: the sim's truth is the pose the frame was drawn at (with the
      // scenario's jitter), the dataset's ground truth knows no jitter.
      if (h.rfind("meas_err_", 0) == 0) continue;
      if (h == "status") {
        EXPECT_EQ(a.rows[k][c], b.rows[k][c]) << "row " << k;
        continue;
      }
      const double x = std::stod(a.rows[k][c]), y = std::stod(b.rows[k][c]);
      if (std::isnan(x)) {
        EXPECT_TRUE(std::isnan(y)) << h << " row " << k;
        continue;
      }
      // Issue 7: within 1e-9 relative (1e-12 floor for values that are zero to rounding; the
      // truth goes through quaternions in the files, exact to ~1e-15 relative).
      EXPECT_LE(std::abs(x - y), 1e-9 * std::max(std::abs(x), std::abs(y)) + 1e-12)
          << h << " row " << k << ": " << x << " vs " << y;
      ++compared;
    }
  }
  EXPECT_GT(compared, 100);
  // Every frame was measured and applied, in both.
  for (std::size_t k = 1; k < a.rows.size(); ++k) EXPECT_EQ(a.rows[k][a.header.size() - 2], "ok");
  // The replay reports the outcome of every image, in its summary and on its output.
  const nlohmann::json j = summary(rep_out);
  EXPECT_EQ(j["replay"]["update_status"]["ok"].get<int>(), 3) << j["replay"].dump(1);
  EXPECT_NE(r.output.find("image outcomes: ok 3"), std::string::npos) << r.output;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

TEST(PrenavReplayApp, AnOutThatCannotBeMadeOrWrittenIsABadArgumentBeforeAnyWork) {
  // Issue 21 N10: exit 1 with a raw "filesystem error" before.
  const fs::path d = dataset("bad_out");
  const fs::path file = kWork / "a_file";
  std::ofstream(file) << "x";
  for (const std::string& out :
       {file.string(), std::string("/proc/prenav_out"), std::string("/sys/prenav_out")}) {
    const Result r = run(d.string() + " --config " + kScenario + " --out " + out + " --no-plots");
    EXPECT_EQ(r.status, 2) << out << "\n" << r.output;
    EXPECT_NE(r.output.find("prenav_replay: --out: cannot create the folder '" + out),
              std::string::npos)
        << r.output;
    EXPECT_EQ(r.output.find("filesystem error"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find(" -> "), std::string::npos) << "no work before it\n" << r.output;
  }
  EXPECT_EQ(slurp(file), "x");
}

TEST(PrenavReplayApp, AModelThatCannotLoadLeavesEveryPreviousResultWhole) {
  // Issue 21 N2: the good estimate_tum.txt was truncated to its header before the model was
  // found broken. A dataset with a camera (and no frame), so the replay loads the model.
  const fs::path d = dataset("model", true);
  const fs::path out = kWork / "model_out";
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string streams = " --mavlink-odometry " + (out / "odometry.csv").string() +
                              " --ros-pose " + (out / "pose.csv").string();
  const Result good = run(d.string() + " --config " + kScenario + " --out " + out.string() +
                          " --no-plots" + streams);
  ASSERT_EQ(good.status, 0) << good.output;
  const std::vector<std::string> files = {"estimate_tum.txt",  "truth_tum.txt", "summary.json",
                                          "runs/run_0000.csv", "odometry.csv",  "pose.csv"};
  std::vector<std::string> before;
  for (const std::string& f : files) before.push_back(slurp(out / f));
  ASSERT_EQ(lines_of(out / "estimate_tum.txt").size(), 7u);
  // The same scenario with a model of NaN vertices.
  std::ofstream(kWork / "nan.obj") << "v nan nan nan\nv nan nan nan\nv nan nan nan\nf 1 2 3\n";
  std::ofstream(kWork / "nan.yaml")
      << "model: nan.obj\nmetres_per_unit: 1\naxes_L: \"x y z\"\norigin_file: [0, 0, 0]\n"
      << "boom_pivot_L_m: [-30, 0, 1.8]\nboom_length_m: 12\nboom_elevation_deg: 30\n";
  std::ifstream in(kScenario);
  std::string t(std::istreambuf_iterator<char>(in), {});
  const std::string model = "../../assets/kc135r.yaml";
  t.replace(t.find(model), model.size(), (kWork / "nan.yaml").string());
  const fs::path broken = kWork / "broken_model.yaml";
  std::ofstream(broken) << t;
  const Result r = run(d.string() + " --config " + broken.string() + " --out " + out.string() +
                       " --no-plots" + streams);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find((kWork / "nan.yaml").string() + ":1: model"), std::string::npos)
      << r.output;
  for (std::size_t k = 0; k < files.size(); ++k) {
    EXPECT_EQ(slurp(out / files[k]), before[k]) << files[k] << " changed";
  }
  EXPECT_EQ(prenav::testing::temporaries(out), std::vector<std::string>{});
}

}  // namespace
