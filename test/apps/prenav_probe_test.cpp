// prenav_probe as a user runs it (issue 21 N15): a frame it cannot decode is named with its
// cam0/data.csv line, counted in the totals, the other frames still probed, and the exit
// status is 2 (bad input) instead of 0 with the frame silently left out.
#include <gtest/gtest.h>

#include "apps/app_runner.hpp"
#include <filesystem>
#include <fstream>
#include <string>
#include <sys/wait.h>
#include <utility>
#include <vector>

namespace {

namespace fs = std::filesystem;
const fs::path kWork = prenav::testing::app_work_dir("prenav_probe_app");

std::vector<std::string> lines_of(const fs::path& p) {
  std::ifstream f(p);
  std::vector<std::string> v;
  for (std::string l; std::getline(f, l);) v.push_back(l);
  return v;
}

TEST(PrenavProbeApp, AnUndecodableFrameIsNamedCountedAndExitsTwo) {
  // A 3 s, one-run copy of the default image scenario, recorded as a dataset (3 frames).
  std::ifstream in(std::string(PRENAV_SOURCE_DIR) + "/config/scenarios/precontact_nav.yaml");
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
  const fs::path data = kWork / "dataset";
  fs::remove_all(data);
  const std::string sim = (fs::path(PRENAV_BINARY_DIR) / "apps" / "prenav_sim").string();
  const int raw = std::system((sim + " " + scenario.string() + " --write-dataset " + data.string() +
                               " --out " + (kWork / "sim_out").string() + " --no-plots > " +
                               (kWork / "sim_output.txt").string() + " 2>&1")
                                  .c_str());
  ASSERT_TRUE(WIFEXITED(raw) && WEXITSTATUS(raw) == 0) << lines_of(kWork / "sim_output.txt").back();

  // The good dataset: every frame probed, exit 0.
  prenav::testing::AppResult r = prenav::testing::run_app(
      "prenav_probe", scenario.string() + " " + data.string() + " --count 6 --quiet", kWork);
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find(" / 3;"), std::string::npos) << r.output;

  // The second frame (cam0/data.csv line 3) made undecodable.
  const std::vector<std::string> cam = lines_of(data / "cam0" / "data.csv");
  ASSERT_EQ(cam.size(), 4u);
  const std::string name = cam[2].substr(cam[2].find(',') + 1);
  const fs::path frame = data / "cam0" / "data" / name;
  std::ofstream(frame, std::ios::trunc) << "not a PNG";
  r = prenav::testing::run_app(
      "prenav_probe", scenario.string() + " " + data.string() + " --count 6 --quiet", kWork);
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("prenav_probe: " + (data / "cam0" / "data.csv").string() +
                          ":3: " + frame.string() + ": cannot be decoded"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find(" / 2;"), std::string::npos) << r.output;  // the other two probed
  EXPECT_NE(r.output.find("frames: 2 probed, 1 unusable (bad input, named above)"),
            std::string::npos)
      << r.output;
}

}  // namespace
