// prenav_ins_demo as a user runs it: an unknown IMU preset is bad input (exit 2); a run exits 0.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
const fs::path kApp = fs::path(PRENAV_BINARY_DIR) / "apps" / "prenav_ins_demo";
// Per process: ctest runs the tests of this file in parallel processes.
const fs::path kWork = fs::path(PRENAV_BINARY_DIR) / "test_output" /
                       ("prenav_ins_demo_app_" + std::to_string(::getpid()));

struct Result {
  int status = -1;
  std::string output;
};

Result run(const std::string& args) {
  fs::create_directories(kWork);
  const fs::path log = kWork / "output.txt";
  const std::string cmd = kApp.string() + " " + args + " > " + log.string() + " 2>&1";
  const int raw = std::system(cmd.c_str());
  std::ifstream f(log);
  return Result{WIFEXITED(raw) ? WEXITSTATUS(raw) : -1,
                std::string(std::istreambuf_iterator<char>(f), {})};
}

TEST(PrenavInsDemoApp, UnknownPresetIsBadInputAndExitsTwo) {
  const Result r = run("--grades no_such_imu --duration 1");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("no_such_imu"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("not found"), std::string::npos) << r.output;
}

TEST(PrenavInsDemoApp, ShortRunPrintsEachGradeAndExitsZero) {
  const Result r = run("--duration 2 --every 1");
  EXPECT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("H764-G"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("HG-1700"), std::string::npos) << r.output;
}

}  // namespace
