// prenav_surface as a user runs it: a bad --config file exits 2 naming the file, line and key.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
const fs::path kApp = fs::path(PRENAV_BINARY_DIR) / "apps" / "prenav_surface";
// Per process: ctest runs the tests of this file in parallel processes.
const fs::path kWork = fs::path(PRENAV_BINARY_DIR) / "test_output" /
                       ("prenav_surface_app_" + std::to_string(::getpid()));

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

TEST(PrenavSurfaceApp, UnknownTopLevelKeyOfTheConfigExitsTwo) {
  fs::create_directories(kWork);
  const fs::path cfg = kWork / "update.yaml";
  std::ofstream(cfg) << "update:\n  search: gauss_newton\nupdat:\n  search: thesis\n";
  const Result r = run("--config " + cfg.string() + " --out " + (kWork / "out").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find(cfg.string() + ":3"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("updat"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("unknown key"), std::string::npos) << r.output;
}

}  // namespace
