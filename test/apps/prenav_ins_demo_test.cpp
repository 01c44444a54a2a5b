// prenav_ins_demo as a user runs it: an unknown IMU preset is bad input (exit 2); a run exits 0.
#include <gtest/gtest.h>

#include "apps/app_runner.hpp"
#include <filesystem>
#include <string>

namespace {

namespace fs = std::filesystem;
const fs::path kWork = prenav::testing::app_work_dir("prenav_ins_demo_app");

using Result = prenav::testing::AppResult;

Result run(const std::string& args) {
  return prenav::testing::run_app("prenav_ins_demo", args, kWork);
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
