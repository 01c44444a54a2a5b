// prenav_surface as a user runs it: a bad --config file exits 2 naming the file, line and key.
#include <gtest/gtest.h>

#include "apps/app_runner.hpp"
#include <algorithm>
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

// Issue 14: another tanker's model and its boom (the camera placed behind its own nozzle),
// and a scenario's camera and update: both run and write their sweeps.
TEST(PrenavSurfaceApp, AnotherTankersModelOrAScenarioIsTaken) {
  const std::string root = PRENAV_SOURCE_DIR;
  for (const std::string& source :
       {"--model " + root + "/assets/kc46a.yaml",
        "--scenario " + root + "/config/scenarios/precontact_nav_kc46a.yaml"}) {
    const fs::path out = kWork / ("surf_" + std::to_string(source.size()));
    const Result r = run(source + " --metric ssd --position precontact --steps 5 --no-plot --out " +
                         out.string());
    ASSERT_EQ(r.status, 0) << r.output;
    std::ifstream f(out / "sweep_precontact_ssd.csv");
    std::string header, line;
    ASSERT_TRUE(std::getline(f, header)) << source;
    int rows = 0;
    double at_zero = -1.0, elsewhere = 0.0;
    while (std::getline(f, line)) {
      ++rows;
      const double score = std::stod(line.substr(line.rfind(',') + 1));
      const double value = std::stod(line.substr(line.find(',') + 1));
      if (value == 0.0) {
        at_zero = score;
      } else {
        elsewhere = std::max(elsewhere, score);
      }
    }
    EXPECT_EQ(rows, 6 * 5) << source;
    // The tanker is in view: the truth pose scores lowest, a perturbed one above it.
    EXPECT_GE(at_zero, 0.0) << source;
    EXPECT_GT(elsewhere, at_zero) << source;
  }
  EXPECT_EQ(run("--scenario x.yaml --config y.yaml --no-plot").status, 2);  // one or the other
}

}  // namespace
