// Interruption of prenav_replay (issue 21 N12), as of prenav_sim (prenav_sim_signal_test.cpp):
// SIGINT or SIGTERM during a real-time replay stops it cleanly; the rows computed until then
// are written (estimate_tum.txt, the live estimate_realtime_tum.txt, the run CSV) with a
// partial summary, nothing half-written is left, and the exit status is 128 + the signal.
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/filter/state.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/io/dataset_writer.hpp>
#include <prenav/sim/scenario.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "apps/app_runner.hpp"
#include <chrono>
#include <filesystem>
#include <fstream>
#include <signal.h>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

namespace {

namespace fs = std::filesystem;
using namespace prenav;
const fs::path kApp = fs::path(PRENAV_BINARY_DIR) / "apps" / "prenav_replay";
// Per process: ctest runs the tests of this file in parallel processes.
const fs::path kWork = fs::path(PRENAV_BINARY_DIR) / "test_output" /
                       ("prenav_replay_signal_" + std::to_string(::getpid()));
const std::string kScenario =
    std::string(PRENAV_SOURCE_DIR) + "/config/scenarios/precontact_nav.yaml";

io::BodyState body(const dynamics::BodyTruth& b) {
  io::BodyState s;
  s.nav = b.nav_state();
  return s;
}

// 60 s of ideal IMU at 100 Hz, truth every second: far too long to finish in real time
// before the signal.
fs::path long_dataset() {
  const fs::path dir = kWork / "dataset";
  fs::remove_all(dir);
  const sim::Scenario s =
      sim::read_scenario(kScenario, {std::string(PRENAV_SOURCE_DIR) + "/config"});
  auto lead = std::make_shared<dynamics::LevelFlight>(s.trajectory);
  const dynamics::Formation wing(lead, s.formation.geometry, s.formation.schedule);
  io::ImuSensorInfo imu;
  imu.rate_hz = 100.0;
  io::DatasetWriter w(dir.string(), imu, std::nullopt);
  const double t0 = s.trajectory.t0_s;
  filter::NominalState x0 = filter::nominal_from(wing.at(t0).nav_state(), lead->at(t0).nav_state());
  x0.lead.t_s = t0;
  w.write_initial_state(x0);
  w.write_truth(t0, body(wing.at(t0)), body(lead->at(t0)));
  for (int i = 1; i <= 6000; ++i) {
    const double t = t0 + i * 0.01;
    w.write_imu(dynamics::ideal_imu(wing, t, 0.01));
    if (i % 100 == 0) w.write_truth(t, body(wing.at(t)), body(lead->at(t)));
  }
  w.close();
  return dir;
}

std::vector<std::string> lines_of(const fs::path& p) {
  std::ifstream f(p);
  std::vector<std::string> v;
  for (std::string l; std::getline(f, l);) v.push_back(l);
  return v;
}

// The file the live stream is being written to (its io::AtomicFile temporary, or the file
// itself where it is written in place), or empty.
fs::path live_stream(const fs::path& out) {
  std::error_code ec;
  for (fs::directory_iterator it(out, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().filename().string().rfind("estimate_realtime_tum.txt", 0) == 0) {
      return it->path();
    }
  }
  return {};
}

void interrupt_and_check(int signo, const std::string& name) {
  fs::create_directories(kWork);
  const fs::path data = long_dataset();
  const fs::path out = kWork / name;
  fs::remove_all(out);
  const std::string log = (kWork / (name + ".log")).string();
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // One open file for both, so neither overwrites the other's lines.
    if (std::freopen(log.c_str(), "w", stdout) == nullptr) _exit(127);
    if (dup2(fileno(stdout), 2) < 0) _exit(127);
    execl(kApp.c_str(), kApp.c_str(), data.c_str(), "--config", kScenario.c_str(), "--out",
          out.c_str(), "--realtime", "--no-plots", static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait for the live stream to hold two rows (no wall-clock assertion: a generous cap only
  // stops a hang).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (std::chrono::steady_clock::now() < deadline) {
    const fs::path tmp = live_stream(out);
    if (!tmp.empty() && lines_of(tmp).size() >= 4) break;  // 2 comment lines, 2 rows
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(kill(pid, signo), 0);
  int raw = 0;
  ASSERT_EQ(waitpid(pid, &raw, 0), pid);
  const std::vector<std::string> output = lines_of(log);
  std::string text;
  for (const std::string& l : output) text += l + "\n";
  ASSERT_TRUE(WIFEXITED(raw)) << "killed by the signal instead of handling it\n" << text;
  EXPECT_EQ(WEXITSTATUS(raw), 128 + signo) << text;
  EXPECT_NE(text.find(std::string("prenav_replay: interrupted (") +
                      (signo == SIGINT ? "SIGINT" : "SIGTERM") + ")"),
            std::string::npos)
      << text;

  // What was computed is written, under the final names; the two TUM files agree in rows.
  const std::vector<std::string> live = lines_of(out / "estimate_realtime_tum.txt");
  const std::vector<std::string> revised = lines_of(out / "estimate_tum.txt");
  EXPECT_GE(live.size(), 4u) << text;
  EXPECT_LT(live.size(), 2u + 61u) << "the replay ran to its end";
  EXPECT_EQ(revised.size(), live.size());
  EXPECT_EQ(lines_of(out / "runs" / "run_0000.csv").size(), live.size());  // 2 comment lines
  std::ifstream f(out / "summary.json");
  ASSERT_TRUE(f.good()) << "no partial summary";
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_TRUE(j.value("partial", false)) << j.dump(1);
  EXPECT_EQ(j.value("interrupted_by", ""), signo == SIGINT ? "SIGINT" : "SIGTERM");
  EXPECT_EQ(j["replay"]["rows"].get<std::size_t>(), live.size() - 2);
  EXPECT_EQ(prenav::testing::temporaries(out), std::vector<std::string>{});
}

TEST(PrenavReplaySignal, SigtermStopsTheRealTimeReplayAndWritesWhatItComputed) {
  interrupt_and_check(SIGTERM, "sigterm");
}

TEST(PrenavReplaySignal, SigintStopsTheRealTimeReplayAndWritesWhatItComputed) {
  interrupt_and_check(SIGINT, "sigint");
}

}  // namespace
