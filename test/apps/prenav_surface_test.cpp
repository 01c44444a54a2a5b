// prenav_surface as a user runs it: a bad --config file exits 2 naming the file, line and key.
#include <gtest/gtest.h>

#include "apps/app_runner.hpp"
#include <filesystem>
#include <fstream>
#include <string>

namespace {

namespace fs = std::filesystem;
const fs::path kWork = prenav::testing::app_work_dir("prenav_surface_app");

using Result = prenav::testing::AppResult;

Result run(const std::string& args) {
  return prenav::testing::run_app("prenav_surface", args, kWork);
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
