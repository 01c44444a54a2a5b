// prenav_sim as a user runs it: exit statuses, error messages, shards merged by --merge equal
// the unsharded run (synthetic sensor, so it takes a second).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "apps/app_runner.hpp"
#include <filesystem>
#include <fstream>
#include <string>
#include <tuple>
#include <vector>

namespace {

namespace fs = std::filesystem;
const fs::path kWork = prenav::testing::app_work_dir("prenav_sim_app");

using Result = prenav::testing::AppResult;

Result run(const std::string& args) { return prenav::testing::run_app("prenav_sim", args, kWork); }

void replace_once(std::string& t, const std::string& a, const std::string& b) {
  const auto p = t.find(a);
  if (p == std::string::npos) throw std::runtime_error("test setup: no '" + a + "'");
  t.replace(p, a.size(), b);
}

// A 3-run, 3 s synthetic-sensor copy of the default scenario, in the build tree.
std::string synthetic_scenario(const std::string& from = "", const std::string& to = "") {
  std::ifstream f(std::string(PRENAV_SOURCE_DIR) + "/config/scenarios/precontact_nav.yaml");
  std::string t(std::istreambuf_iterator<char>(f), {});
  replace_once(t, "name: precontact_nav", "name: app_test");
  replace_once(t, "duration_s: 60", "duration_s: 3");
  replace_once(t, "runs: 30", "runs: 3");
  replace_once(t, "type: image", "type: synthetic");
  replace_once(t, "../../assets/kc135r.yaml",
               std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml");
  if (!from.empty()) replace_once(t, from, to);
  fs::create_directories(kWork);
  const fs::path p = kWork / (from.empty() ? "app_test.yaml" : "app_test_bad.yaml");
  std::ofstream(p) << t;
  return p.string();
}

nlohmann::json summary_without_timings(const fs::path& dir) {
  std::ifstream f(dir / "summary.json");
  nlohmann::json j = nlohmann::json::parse(f);
  j.erase("wall_s");
  j.erase("update_latency_ms");
  return j;
}

// A run CSV with its latency_ms column (the 34th, a wall-clock measurement) blanked.
std::string without_latency(const fs::path& csv) {
  std::ifstream f(csv);
  std::string out, line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') {
      out += line + "\n";
      continue;
    }
    std::size_t p = 0;
    for (int c = 0; c < 33 && p != std::string::npos; ++c) p = line.find(',', p + 1);
    const std::size_t q = p == std::string::npos ? p : line.find(',', p + 1);
    out += (p == std::string::npos || q == std::string::npos ? line
                                                             : line.substr(0, p) + line.substr(q)) +
           "\n";
  }
  return out;
}

TEST(PrenavSimApp, HelpExitsZero) {
  const Result r = run("--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.output.find("--shard"), std::string::npos);
  EXPECT_NE(r.output.find("--merge"), std::string::npos);
}

TEST(PrenavSimApp, ConfigErrorExitsTwoNamingFileLineAndKey) {
  const std::string path = synthetic_scenario("  rate_hz: 1\n", "  rate_hz: -1\n");
  const Result r = run(path + " --no-plots --out " + (kWork / "bad").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find(path + ":"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("sensor.rate_hz"), std::string::npos) << r.output;
}

TEST(PrenavSimApp, BadArgumentsExitTwo) {
  const std::string path = synthetic_scenario();
  EXPECT_EQ(run(path + " --shard 2/2 --no-plots").status, 2);
  EXPECT_EQ(run(path + " --shard banana --no-plots").status, 2);
  EXPECT_EQ(run(path + " --runs 0 --no-plots").status, 2);
  EXPECT_EQ(run("/no/such/scenario.yaml --no-plots").status, 2);
}

TEST(PrenavSimApp, MergedShardsEqualTheUnshardedRun) {
  const std::string path = synthetic_scenario();
  const fs::path whole = kWork / "whole", s0 = kWork / "s0", s1 = kWork / "s1",
                 merged = kWork / "merged";
  for (const fs::path& d : {whole, s0, s1, merged}) fs::remove_all(d);
  ASSERT_EQ(run(path + " --seed 5 --threads 2 --no-plots --out " + whole.string()).status, 0);
  ASSERT_EQ(run(path + " --seed 5 --shard 0/2 --threads 1 --no-plots --out " + s0.string()).status,
            0);
  ASSERT_EQ(run(path + " --seed 5 --shard 1/2 --threads 1 --no-plots --out " + s1.string()).status,
            0);
  const Result m =
      run("--merge " + s0.string() + " " + s1.string() + " --no-plots --out " + merged.string());
  ASSERT_EQ(m.status, 0) << m.output;
  EXPECT_EQ(summary_without_timings(merged).dump(), summary_without_timings(whole).dump());
  // Every run file of the unsharded output appears in the merged one, byte for byte but for
  // the measured latency column.
  for (const auto& e : fs::directory_iterator(whole / "runs")) {
    EXPECT_EQ(without_latency(e.path()), without_latency(merged / "runs" / e.path().filename()))
        << e.path();
  }
  // A shard alone is not the ensemble.
  EXPECT_EQ(run("--merge " + s0.string() + " --no-plots --out " + (kWork / "half").string()).status,
            2);
}

}  // namespace

// ---- issue 14: bad input that got through -------------------------------------------------

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

}  // namespace

TEST(PrenavSimApp, RangeMessagesSayWhatIsAllowed) {
  for (const std::string bad : {"--runs 0", "--runs -1", "--threads 0", "--seed -1"}) {
    const Result r = run(synthetic_scenario() + " --no-plots " + bad);
    EXPECT_EQ(r.status, 2) << bad << "\n" << r.output;
    const std::string option = bad.substr(0, bad.find(' '));
    EXPECT_NE(r.output.find("prenav_sim: " + option + ": must be"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("1797"), std::string::npos) << r.output;  // no 309-digit bound
  }
}

TEST(PrenavSimApp, AnOutputFolderThatCannotBeMadeIsABadArgumentBeforeAnyRun) {
  const fs::path file = kWork / "a_file";
  fs::create_directories(kWork);
  std::ofstream(file) << "x";
  for (const std::string option : {"--out", "--write-dataset"}) {
    const Result r = run(synthetic_scenario() + " --no-plots " + option + " " + file.string() +
                         (option == "--out" ? "" : " --out " + (kWork / "ok").string()));
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find(option + ": cannot create"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("finished runs are kept"), std::string::npos) << r.output;
  }
}

TEST(PrenavSimApp, TextThatIsNotUtf8IsRefusedAndTheGoodSummaryThereSurvives) {
  // The ensemble used to run, then fail writing summary.json (exit 1).
  const fs::path out = kWork / "utf8";
  ASSERT_EQ(run(synthetic_scenario() + " --no-plots --out " + out.string()).status, 0);
  const std::string good = slurp(out / "summary.json");
  ASSERT_FALSE(good.empty());
  const std::string path = synthetic_scenario("straight and level", "straight and level \xe9t\xe9");
  const Result r = run(path + " --no-plots --out " + out.string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find(path + ":5: scenario.description"), std::string::npos) << r.output;
  EXPECT_EQ(slurp(out / "summary.json"), good);
}

TEST(PrenavSimApp, ADirectoryAsTheConfigIsSaidToBeOne) {
  fs::create_directories(kWork / "a_folder");
  const Result r = run((kWork / "a_folder").string() + " --no-plots");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("is a directory"), std::string::npos) << r.output;
}

TEST(PrenavSimApp, ABrokenModelExitsTwoNamingTheSidecarsModelKey) {
  fs::create_directories(kWork);
  std::ofstream(kWork / "nan.obj") << "v nan nan nan\nv nan nan nan\nv nan nan nan\nf 1 2 3\n";
  std::ofstream(kWork / "nan.yaml")
      << "model: nan.obj\nmetres_per_unit: 1\naxes_L: \"x y z\"\norigin_file: [0, 0, 0]\n"
      << "boom_pivot_L_m: [-30, 0, 1.8]\nboom_length_m: 12\nboom_elevation_deg: 30\n";
  const std::string path = synthetic_scenario("type: synthetic", "type: image");
  std::string t = slurp(path);
  replace_once(t, std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml",
               (kWork / "nan.yaml").string());
  std::ofstream(path) << t;
  const Result r = run(path + " --no-plots --out " + (kWork / "nan_out").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find((kWork / "nan.yaml").string() + ":1: model"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("not a finite point"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("finished runs are kept"), std::string::npos) << r.output;
}

TEST(PrenavSimApp, AnEnsembleWithoutOneAppliedUpdateSaysSoAndExitsThree) {
  // Every frame blank from the start: the synthetic sensor never measures.
  std::string path = synthetic_scenario();
  std::string t = slurp(path);
  t += "faults:\n  start_s: 0\n  blank:\n    probability: 1.0\n    level: 0\n";
  std::ofstream(path) << t;
  const fs::path out = kWork / "none_applied";
  const Result r = run(path + " --no-plots --out " + out.string());
  EXPECT_EQ(r.status, 3) << r.output;
  EXPECT_NE(r.output.find("NO UPDATE WAS APPLIED"), std::string::npos) << r.output;
  const nlohmann::json j = nlohmann::json::parse(slurp(out / "summary.json"));
  EXPECT_TRUE(j.value("no_update_applied", false)) << j.dump(2);
  EXPECT_TRUE(j["nis"]["mean"].is_null()) << j["nis"].dump();  // not computed: null, not 0
}

TEST(PrenavSimApp, AOneRunEnsembleSaysItsSpreadWasNotComputed) {
  // Issue 21 N9: max_sigma of one run is null in summary.json, and the console says "not
  // computed" instead of printing 0 or nan.
  const fs::path out = kWork / "one_run";
  fs::remove_all(out);
  const Result r = run(synthetic_scenario() + " --runs 1 --no-plots --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(slurp(out / "summary.json"));
  EXPECT_EQ(j["position_error_m"]["max_sigma"], nlohmann::json::parse("[null, null, null]"))
      << j["position_error_m"].dump();
  EXPECT_NE(r.output.find("max ensemble sigma (m)      not computed"), std::string::npos)
      << r.output;
  EXPECT_EQ(r.output.find("nan"), std::string::npos) << r.output;
}

TEST(PrenavSimApp, RendererSizesItCannotDrawAreRefusedBeforeAnyRun) {
  // Issue 21 N11: these passed validation and failed at run time (exit 1, no file:line).
  for (const auto& [from, to, key] :
       {std::tuple<std::string, std::string, std::string>{"width_px: 320", "width_px: 1000000",
                                                          "sensor.image.renderer.camera.width_px"},
        {"max_tiles: 16", "max_tiles: 10000", "sensor.image.renderer.max_tiles"}}) {
    const std::string path = synthetic_scenario(from, to);
    const Result r = run(path + " --no-plots --out " + (kWork / "too_big").string());
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find(path + ":"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(": " + key + ": must be"), std::string::npos) << r.output;
  }
}

TEST(PrenavSimApp, WriteDatasetWithMoreThanOneRunIsRefused) {
  // Issue 21 N16: "--runs 2" printed "2 of 2 runs" and made one dataset. A dataset is one run.
  const fs::path data = kWork / "two_run_dataset";
  fs::remove_all(data);
  const Result r = run(synthetic_scenario() + " --no-plots --runs 2 --write-dataset " +
                       data.string() + " --out " + (kWork / "two_run_out").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("prenav_sim: --write-dataset records one run, --runs 2 asks for 2"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(data / "imu0")) << "refused before any run";
  // Without --runs the first of the scenario's 3 runs is recorded, and said so.
  const Result one = run(synthetic_scenario() + " --no-plots --write-dataset " + data.string() +
                         " --out " + (kWork / "two_run_out").string());
  ASSERT_EQ(one.status, 0) << one.output;
  EXPECT_NE(one.output.find("run 0 (of the scenario's 3) recorded as a dataset"), std::string::npos)
      << one.output;
  EXPECT_EQ(one.output.find("3 of 3 runs"), std::string::npos) << one.output;
  EXPECT_TRUE(fs::exists(data / "imu0" / "data.csv"));
}

namespace {}  // namespace

TEST(PrenavSimApp, ADatasetWriteThatFailsNamesTheFileAndLeavesTheGoodDatasetWhole) {
  // Issue 21 N3: a disk that fills up while --write-dataset writes. A good dataset first.
  const fs::path data = kWork / "full_disk";
  fs::remove_all(data);
  const std::string args = synthetic_scenario("duration_s: 3", "duration_s: 10") +
                           " --no-plots --write-dataset " + data.string() + " --out " +
                           (kWork / "full_disk_out").string();
  ASSERT_EQ(run(args).status, 0);
  const std::string good_imu = slurp(data / "imu0" / "data.csv");
  ASSERT_GT(good_imu.size(), 128u * 1024u) << "the limit below must cut it";
  // The same again with every file limited to 32-64 KiB (ulimit -f counts 512 B blocks in
  // dash, 1 KiB in bash): the write that passes it fails with EFBIG, as on a full disk.
  const fs::path log = kWork / "full_disk.txt";
  const std::string cmd = "ulimit -f 64; trap '' XFSZ; exec " +
                          (fs::path(PRENAV_BINARY_DIR) / "apps" / "prenav_sim").string() + " " +
                          args + " > " + log.string() + " 2>&1";
  const int raw = std::system(cmd.c_str());
  const std::string output = slurp(log);
  ASSERT_TRUE(WIFEXITED(raw)) << output;
  EXPECT_EQ(WEXITSTATUS(raw), 1) << output;  // a failure while running, not bad input
  // One message naming the file in the dataset folder and the reason.
  EXPECT_NE(output.find("prenav_sim: error writing " + (data / "imu0" / "data.csv").string() +
                        ": File too large"),
            std::string::npos)
      << output;
  // Nothing half-written under a final name, and the previous dataset whole.
  EXPECT_EQ(slurp(data / "imu0" / "data.csv"), good_imu);
  EXPECT_EQ(prenav::testing::temporaries(data), std::vector<std::string>{});
}
