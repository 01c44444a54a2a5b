// --overlay and --mcap as a user runs them (issue 24): on a short recorded run (the consumer
// test's 6 s scenario, frames the prediction draws), prenav_replay writes the overlay video
// with one frame per image and an MCAP file that the Python mcap library reads back with
// every channel, schema and message count expected; the run's estimates are those of a replay
// without them; bad uses are refused with exit status 2. The MCAP part needs the venv of
// scripts/make-viz-venv.sh (or $PRENAV_VIZ_PYTHON) and is skipped, said so, without it.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>

#include "apps/app_runner.hpp"
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;
using Result = prenav::testing::AppResult;
const fs::path kWork = prenav::testing::app_work_dir("viz_app");
const std::string kScenario = std::string(PRENAV_SOURCE_DIR) + "/test/consumer/short_scenario.yaml";

// The recorded run, made once per process (about a second).
const fs::path& dataset() {
  static const fs::path dir = [] {
    const fs::path d = kWork / "dataset";
    const Result r =
        prenav::testing::run_app("prenav_sim",
                                 kScenario + " --write-dataset " + d.string() + " --out " +
                                     (kWork / "sim").string() + " --no-plots",
                                 kWork);
    EXPECT_EQ(r.status, 0) << r.output;
    return d;
  }();
  return dir;
}

Result replay(const std::string& out, const std::string& extra) {
  return prenav::testing::run_app("prenav_replay",
                                  dataset().string() + " --config " + kScenario + " --out " +
                                      (kWork / out).string() + " --no-plots " + extra,
                                  kWork);
}

// A run CSV without its measured column (latency_ms: wall time, differs run to run).
std::vector<std::string> csv_without_latency(const fs::path& p) {
  std::ifstream f(p);
  std::vector<std::string> rows;
  int latency = -1;
  for (std::string line; std::getline(f, line);) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    if (latency < 0) {
      for (std::size_t i = 0; i < cells.size(); ++i)
        if (cells[i] == "latency_ms") latency = static_cast<int>(i);
    } else if (static_cast<std::size_t>(latency) < cells.size()) {
      cells.erase(cells.begin() + latency);
    }
    std::string joined;
    for (const std::string& c : cells) joined += c + ",";
    rows.push_back(joined);
  }
  return rows;
}

int images_of(const fs::path& out) {
  std::ifstream f(out / "summary.json");
  return nlohmann::json::parse(f)["replay"]["images"].get<int>();
}

std::string viz_python() {
  if (const char* env = std::getenv("PRENAV_VIZ_PYTHON"); env != nullptr && *env != '\0') {
    return env;
  }
  return std::string(PRENAV_SOURCE_DIR) + "/.venv-viz/bin/python";
}

bool have_mcap() {
  return std::system(("'" + viz_python() + "' -c 'import mcap' >/dev/null 2>&1").c_str()) == 0;
}

TEST(VizApp, OverlayWritesOneVideoFramePerImageAndChangesNoEstimate) {
  const Result plain = replay("plain", "");
  ASSERT_EQ(plain.status, 0) << plain.output;
  const fs::path ov = kWork / "overlay";
  const Result shown = replay("shown", "--overlay " + ov.string() + " --overlay-png");
  ASSERT_EQ(shown.status, 0) << shown.output;
  EXPECT_EQ(csv_without_latency(kWork / "plain" / "runs" / "run_0000.csv"),
            csv_without_latency(kWork / "shown" / "runs" / "run_0000.csv"));
  const int images = images_of(kWork / "shown");
  ASSERT_GT(images, 2);
  cv::VideoCapture video((ov / "overlay.mp4").string());
  ASSERT_TRUE(video.isOpened());
  int frames = 0;
  for (cv::Mat f; video.read(f); ++frames) {
  }
  // Every image of this run reaches the image update (no bad image, no repeated frame).
  EXPECT_EQ(frames, images);
  int pngs = 0;
  for (const auto& e : fs::directory_iterator(ov)) pngs += e.path().extension() == ".png";
  EXPECT_EQ(pngs, images);
  EXPECT_TRUE(prenav::testing::temporaries(ov).empty());
}

TEST(VizApp, BadUsesAreRefusedBeforeAnyWork) {
  const Result realtime = replay("rt", "--realtime --overlay " + (kWork / "ov_rt").string());
  EXPECT_EQ(realtime.status, 2) << realtime.output;
  EXPECT_NE(realtime.output.find("--realtime"), std::string::npos) << realtime.output;
  const Result no_python =
      replay("np", "--mcap " + (kWork / "x.mcap").string() + " --mcap-python /nonexistent/python");
  EXPECT_EQ(no_python.status, 2) << no_python.output;
  EXPECT_NE(no_python.output.find("--mcap: '/nonexistent/python' cannot import"), std::string::npos)
      << no_python.output;
  EXPECT_FALSE(fs::exists(kWork / "np" / "summary.json"));  // refused before the replay
  const Result folder = replay("fo", "--mcap " + kWork.string());
  EXPECT_EQ(folder.status, 2) << folder.output;
}

TEST(VizApp, McapHoldsEveryChannelWithItsSchemaAndCount) {
  if (!have_mcap()) {
    GTEST_SKIP() << viz_python()
                 << " cannot import mcap: run scripts/make-viz-venv.sh (or set "
                    "PRENAV_VIZ_PYTHON) to run this test";
  }
  const fs::path file = kWork / "run.mcap";
  const Result r = replay("mcap", "--mcap " + file.string() + " --mcap-python " + viz_python());
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_FALSE(fs::exists(file.string() + ".parts"));  // the bundle is removed once written
  const std::string cmd = "'" + viz_python() + "' " + PRENAV_SOURCE_DIR +
                          "/scripts/check_mcap.py " + file.string() + " > " +
                          (kWork / "check.json").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "check_mcap.py found errors: see " << kWork;
  std::ifstream f(kWork / "check.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_TRUE(j["ok"].get<bool>());
  // Rows: one per logged epoch (the run CSV's rows); frames: one per image.
  const int rows =
      static_cast<int>(csv_without_latency(kWork / "mcap" / "runs" / "run_0000.csv").size()) -
      2;  // the comment line and the header
  const int images = images_of(kWork / "mcap");
  const std::map<std::string, std::pair<std::string, int>> expected = {
      {"/camera/image", {"foxglove.CompressedImage", images}},
      {"/camera/overlay", {"foxglove.CompressedImage", images}},
      {"/camera/calibration", {"foxglove.CameraCalibration", images}},
      {"/tf", {"foxglove.FrameTransforms", rows}},
      {"/tanker/pose/estimate", {"foxglove.PoseInFrame", rows}},
      {"/tanker/pose/truth", {"foxglove.PoseInFrame", rows}},
      {"/tanker/pose/covariance", {"prenav.PoseCovariance", rows}},
      {"/tanker/uncertainty", {"foxglove.SceneUpdate", rows}},
      {"/receiver/pose", {"foxglove.PoseInFrame", rows}},
      {"/tanker/model", {"foxglove.SceneUpdate", 1}},
      {"/status", {"prenav.FrameStatus", rows}},
      {"/log", {"foxglove.Log", images}},
      {"/summary", {"prenav.Summary", 1}}};
  EXPECT_EQ(j["channels"].size(), expected.size());
  // The Foxglove layout README ships names only topics this file has, and only fields their
  // schemas declare ("/status.err_m").
  std::ifstream layout_file(std::string(PRENAV_SOURCE_DIR) + "/docs/foxglove_layout.json");
  const nlohmann::json layout = nlohmann::json::parse(layout_file);
  int named = 0;
  const std::function<void(const nlohmann::json&)> walk = [&](const nlohmann::json& v) {
    if (v.is_object()) {
      for (const auto& [k, x] : v.items()) {
        if (!k.empty() && k[0] == '/') {
          EXPECT_TRUE(j["channels"].contains(k)) << "layout topic " << k;
          ++named;
        }
        walk(x);
      }
    } else if (v.is_array()) {
      for (const auto& x : v) walk(x);
    } else if (v.is_string()) {
      const std::string s = v.get<std::string>();
      if (s.empty() || s[0] != '/') return;
      const std::string topic = s.substr(0, s.find('.'));
      ASSERT_TRUE(j["channels"].contains(topic)) << "layout path " << s;
      if (s.size() > topic.size()) {
        const std::vector<std::string> fields = j["channels"][topic]["fields"];
        const std::string field = s.substr(topic.size() + 1);
        EXPECT_NE(std::find(fields.begin(), fields.end(), field), fields.end()) << s;
      }
      ++named;
    }
  };
  walk(layout);
  EXPECT_GT(named, 8);
  for (const auto& [topic, want] : expected) {
    ASSERT_TRUE(j["channels"].contains(topic)) << topic;
    const nlohmann::json& c = j["channels"][topic];
    EXPECT_EQ(c["schema"].get<std::string>(), want.first) << topic;
    EXPECT_EQ(c["schema_encoding"].get<std::string>(), "jsonschema") << topic;
    EXPECT_EQ(c["message_encoding"].get<std::string>(), "json") << topic;
    EXPECT_EQ(c["count"].get<int>(), want.second) << topic;
    EXPECT_EQ(c["counted"].get<int>(), want.second) << topic;
  }
}

}  // namespace
