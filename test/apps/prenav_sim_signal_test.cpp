// Interruption (issue 8.4): SIGINT or SIGTERM during prenav_sim keeps the finished runs' CSVs,
// writes a partial summary of exactly those runs, and exits non-zero (128 + the signal).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <signal.h>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
const fs::path kApp = fs::path(PRENAV_BINARY_DIR) / "apps" / "prenav_sim";
// Per process: ctest runs the tests of this file in parallel processes.
const fs::path kWork = fs::path(PRENAV_BINARY_DIR) / "test_output" /
                       ("prenav_sim_signal_" + std::to_string(::getpid()));

void replace_once(std::string& t, const std::string& a, const std::string& b) {
  const auto p = t.find(a);
  if (p == std::string::npos) throw std::runtime_error("test setup: no '" + a + "'");
  t.replace(p, a.size(), b);
}

// A synthetic-sensor ensemble far too long to finish before the signal (1000 runs x 20 s).
std::string long_scenario() {
  std::ifstream f(std::string(PRENAV_SOURCE_DIR) + "/config/scenarios/precontact_nav.yaml");
  std::string t(std::istreambuf_iterator<char>(f), {});
  replace_once(t, "name: precontact_nav", "name: signal_test");
  replace_once(t, "duration_s: 60", "duration_s: 20");
  replace_once(t, "runs: 30", "runs: 1000");
  replace_once(t, "type: image", "type: synthetic");
  replace_once(t, "../../assets/kc135r.yaml",
               std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml");
  fs::create_directories(kWork);
  const fs::path p = kWork / "signal_test.yaml";
  std::ofstream(p) << t;
  return p.string();
}

int count_runs(const fs::path& out) {
  int n = 0;
  std::error_code ec;
  for (fs::directory_iterator it(out / "runs", ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ".csv") ++n;
  }
  return n;
}

void interrupt_and_check(int signo, int expected_status, const std::string& name) {
  const std::string config = long_scenario();
  const fs::path out = kWork / name;
  fs::remove_all(out);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string log = (kWork / (name + ".log")).string();
    if (std::freopen(log.c_str(), "w", stdout) == nullptr) _exit(127);
    if (std::freopen(log.c_str(), "a", stderr) == nullptr) _exit(127);
    execl(kApp.c_str(), kApp.c_str(), config.c_str(), "--threads", "2", "--no-plots", "--out",
          out.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait for two finished runs (no wall-clock assertion: a generous cap only stops a hang).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (count_runs(out) < 2 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(kill(pid, signo), 0);
  int raw = 0;
  ASSERT_EQ(waitpid(pid, &raw, 0), pid);
  ASSERT_TRUE(WIFEXITED(raw)) << "killed by the signal instead of handling it";
  EXPECT_EQ(WEXITSTATUS(raw), expected_status);

  const int on_disk = count_runs(out);
  EXPECT_GE(on_disk, 2);
  EXPECT_LT(on_disk, 1000);
  for (const auto& e : fs::directory_iterator(out / "runs")) {
    EXPECT_NE(e.path().extension(), ".part") << "a half-written run file was left";
  }
  std::ifstream f(out / "summary.json");
  ASSERT_TRUE(f.good()) << "no partial summary";
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_TRUE(j.value("partial", false));
  EXPECT_EQ(j.value("interrupted_by", ""), signo == SIGINT ? "SIGINT" : "SIGTERM");
  EXPECT_EQ(j.value("runs_requested", 0), 1000);
  // The summary covers exactly the runs whose CSVs were written.
  EXPECT_EQ(j.value("runs", -1), on_disk);
}

TEST(PrenavSimSignal, SigtermKeepsFinishedRunsAndWritesAPartialSummary) {
  interrupt_and_check(SIGTERM, 128 + SIGTERM, "sigterm");
}

TEST(PrenavSimSignal, SigintKeepsFinishedRunsAndWritesAPartialSummary) {
  interrupt_and_check(SIGINT, 128 + SIGINT, "sigint");
}

}  // namespace
