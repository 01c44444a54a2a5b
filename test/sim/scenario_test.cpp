// Every shipped scenario reads; a bad one is refused naming file:line:key.
#include <prenav/geo/units.hpp>
#include <prenav/io/config.hpp>
#include <prenav/sim/scenario.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

using prenav::geo::kPi;

namespace prenav::sim {
namespace {

namespace fs = std::filesystem;
const std::string kScenarios = std::string(PRENAV_SOURCE_DIR) + "/config/scenarios";
std::vector<std::string> dirs() { return {std::string(PRENAV_SOURCE_DIR) + "/config"}; }

TEST(Scenario, EveryShippedScenarioReads) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(kScenarios)) {
    if (e.path().extension() != ".yaml") continue;
    if (e.path().filename().string()[0] == '.') continue;  // a script's temporary copy
    // The closed-loop files are another format (scripts/closed_loop/config.py, tested by
    // test/closed_loop/test_closed_loop.py); their base scenarios are read here.
    if (e.path().filename().string().rfind("closed_loop_", 0) == 0) continue;
    SCOPED_TRACE(e.path().string());
    const Scenario s = read_scenario(e.path().string(), dirs());
    EXPECT_EQ(s.name, e.path().stem().string());  // output folders are named after the file
    EXPECT_EQ(s.runs, 30);
    EXPECT_DOUBLE_EQ(s.duration_s, 60.0);
    if (s.sensor == SensorKind::kImage) {
      EXPECT_TRUE(fs::exists(s.image.model_path));
      EXPECT_TRUE(fs::exists(s.image.truth_model_path));
    }
    ++n;
  }
  EXPECT_GE(n, 14);  // 5 thesis scenarios, their 5 free-inertial baselines, 4 new ones
}

TEST(Scenario, DefaultIsThePrecontactImageCase) {
  const Scenario s = read_scenario(kScenarios + "/precontact_nav.yaml", dirs());
  EXPECT_EQ(s.sensor, SensorKind::kImage);
  EXPECT_DOUBLE_EQ(s.sensor_rate_hz, 1.0);
  EXPECT_EQ(s.filter.imu.name, "H764-G");
  EXPECT_EQ(s.formation.schedule.mode, dynamics::FormationSchedule::Mode::kPrecontact);
  EXPECT_FALSE(s.initial_error.any());
}

TEST(Scenario, IcErrorScenarioHasTheThesisErrors) {
  const Scenario s = read_scenario(kScenarios + "/precontact_ic_error.yaml", dirs());
  EXPECT_DOUBLE_EQ(s.initial_error.lead_position_ned_sigma_m.y(), 5.0);
  EXPECT_NEAR(s.initial_error.lead_rpy_sigma_rad.x(), 2.0 * kPi / 180.0, 1e-15);
  EXPECT_TRUE(s.initial_error.enlarge_covariance);
}

std::string write_temp(const std::string& name, const std::string& text) {
  const fs::path p = fs::path(PRENAV_BINARY_DIR) / "test_output" / "scenarios" / name;
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
  return p.string();
}

// The default scenario's text, its model path made absolute (the copy lives in the build tree).
std::string shipped_text() {
  std::ifstream f(kScenarios + "/precontact_nav.yaml");
  std::string text(std::istreambuf_iterator<char>(f), {});
  const std::string rel = "../../assets/kc135r.yaml";
  text.replace(text.find(rel), rel.size(), std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml");
  return text;
}

TEST(Scenario, MisspeltKeyIsRefusedWithFileLineAndKey) {
  std::string text = shipped_text();
  text.replace(text.find("\n  rate_hz: 1\n"), 14, "\n  rate_hz: 1\n  rat_hz: 2\n");
  const std::string path = write_temp("typo.yaml", text);
  try {
    read_scenario(path, dirs());
    FAIL() << "accepted";
  } catch (const io::ConfigError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.key(), "sensor.rat_hz");
    EXPECT_GT(e.line(), 1);
  }
}

TEST(Scenario, MissingModelIsRefused) {
  std::string text = shipped_text();
  const std::string abs = std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml";
  text.replace(text.find(abs), abs.size(), "no_such_model.yaml");
  try {
    read_scenario(write_temp("nomodel.yaml", text), dirs());
    FAIL() << "accepted";
  } catch (const io::ConfigError& e) {
    EXPECT_EQ(e.key(), "sensor.image.model");
  }
}

TEST(Scenario, AModelWithoutItsBoomIsRefusedWhereTheFormationComesFromIt) {
  // Issue 21 M3: a sidecar without boom keys silently got the KC-135's formation.
  const fs::path dir =
      fs::path(write_temp("boomless.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")).parent_path();
  const std::string sidecar = write_temp(
      "boomless.yaml", "model: " + (dir / "boomless.obj").string() +
                           "\nmetres_per_unit: 1\naxes_L: \"x y z\"\norigin_file: [0, 0, 0]\n"
                           "boom_length_m: 10\n");
  std::string text = shipped_text();
  const std::string abs = std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml";
  text.replace(text.find(abs), abs.size(), sidecar);
  const std::string path = write_temp("boomless_scenario.yaml", text);
  try {
    read_scenario(path, dirs());
    FAIL() << "accepted";
  } catch (const io::ConfigError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.key(), "sensor.image.model");
    EXPECT_GT(e.line(), 1);
    EXPECT_NE(std::string(e.what()).find("lacks boom_pivot_L_m, boom_elevation_deg"),
              std::string::npos)
        << e.what();
  }
  // The scenario's own formation.geometry boom: accepted, and it is the boom used.
  text.replace(text.find("  mode: precontact\n"), 18,
               "  mode: precontact\n  geometry:\n    boom_length_m: 9.5\n");
  const Scenario s = read_scenario(write_temp("boomless_given.yaml", text), dirs());
  EXPECT_EQ(s.formation.geometry.boom_length_m, 9.5);
}

TEST(Scenario, NegativeRunsAndShortTrajectoryAreRefused) {
  std::string text = shipped_text();
  text.replace(text.find("runs: 30"), 8, "runs: 0");
  EXPECT_THROW(read_scenario(write_temp("runs.yaml", text), dirs()), io::ConfigError);
  text = shipped_text();
  text.replace(text.find("duration_s: 62"), 14, "duration_s: 30");
  try {
    read_scenario(write_temp("short.yaml", text), dirs());
    FAIL() << "accepted";
  } catch (const io::ConfigError& e) {
    EXPECT_EQ(e.key(), "trajectory.duration_s");
  }
}

}  // namespace
}  // namespace prenav::sim

namespace prenav::sim {
namespace {

// Issue 14: an imu_preset given as a path was resolved against the current directory, while
// model paths were resolved against the scenario file, and its error lost the scenario's line.
TEST(Scenario, AnImuPresetPathIsRelativeToTheScenarioFile) {
  std::ifstream f(kScenarios + "/precontact_nav.yaml");
  std::string t(std::istreambuf_iterator<char>(f), {});
  const auto swap = [&](const std::string& a, const std::string& b) {
    const auto p = t.find(a);
    ASSERT_NE(p, std::string::npos) << a;
    t.replace(p, a.size(), b);
  };
  swap("imu_preset: h764g", "imu_preset: presets/my_grade.yaml");
  swap("../../assets/kc135r.yaml", std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml");
  const std::string path = write_temp("imu_path.yaml", t);
  const fs::path presets = fs::path(path).parent_path() / "presets";
  fs::create_directories(presets);
  fs::copy_file(std::string(PRENAV_SOURCE_DIR) + "/config/imu/h764g.yaml",
                presets / "my_grade.yaml", fs::copy_options::overwrite_existing);
  // Read from another working directory: the path is the file's, not the shell's.
  const fs::path cwd = fs::current_path();
  fs::current_path(fs::temp_directory_path());
  const Scenario s = read_scenario(path, dirs());
  EXPECT_EQ(s.filter.imu.name, "H764-G");
  fs::remove(presets / "my_grade.yaml");
  try {
    read_scenario(path, dirs());
    ADD_FAILURE() << "a missing preset file was accepted";
  } catch (const io::ConfigError& e) {
    EXPECT_EQ(e.file(), path) << e.what();
    EXPECT_EQ(e.key(), "filter.imu_preset") << e.what();
    EXPECT_GT(e.line(), 0) << e.what();
    EXPECT_NE(std::string(e.what()).find((presets / "my_grade.yaml").lexically_normal().string()),
              std::string::npos)
        << e.what();
  }
  fs::current_path(cwd);
}

}  // namespace
}  // namespace prenav::sim
