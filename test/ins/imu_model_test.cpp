// IMU presets (Table 4.1): conversion to SI, the noise densities, preset lookup, validation.
#include <prenav/geo/units.hpp>
#include <prenav/ins/imu_model.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

using prenav::geo::kPi;

namespace prenav::ins {
namespace {
const std::string kConfigDir = std::string(PRENAV_SOURCE_DIR) + "/config";

// A complete, valid preset with each key on a known line (line n+1 for the n-th key below).
std::string preset_text(const std::string& replace_key = "", const std::string& with = "") {
  const char* lines[] = {"name: test-grade",
                         "sample_interval_ms: 10.0",
                         "gyro_bias_sigma_deg_per_hr: 1.0",
                         "gyro_bias_time_constant_hr: 1",
                         "arw_deg_per_sqrt_hr: 0.3",
                         "gyro_scale_factor_sigma_ppm: 150",
                         "accel_bias_sigma_m_per_s2: 0.0098",
                         "accel_bias_time_constant_hr: 1",
                         "vrw_m_per_s_per_sqrt_hr: 0.57",
                         "accel_scale_factor_sigma_ppm: 300"};
  std::string out;
  for (const char* raw : lines) {
    const std::string line = raw;
    const std::string key = line.substr(0, line.find(':'));
    if (key == replace_key) {
      if (!with.empty()) out += with + "\n";
    } else {
      out += line + "\n";
    }
  }
  return out;
}

TEST(InsImuModel, Hg1700PresetIsTable41InSI) {
  const ImuErrorModel m = load_imu_preset(kConfigDir + "/imu/hg1700.yaml");
  // Hand conversions: deg/hr -> rad/s is pi/180/3600, deg/sqrt(hr) -> rad/sqrt(s) is pi/180/60,
  // (m/s)/sqrt(hr) -> (m/s)/sqrt(s) is 1/60, hr -> s is 3600, ppm is 1e-6.
  EXPECT_EQ(m.name, "HG-1700");
  EXPECT_DOUBLE_EQ(m.sample_interval_s, 0.010);
  EXPECT_NEAR(m.gyro_bias_sigma_rad_per_s, 4.84813681109536e-6, 1e-18);
  EXPECT_DOUBLE_EQ(m.gyro_bias_time_constant_s, 3600.0);
  EXPECT_NEAR(m.gyro_arw_rad_per_sqrt_s, 8.72664625997165e-5, 1e-17);
  EXPECT_DOUBLE_EQ(m.gyro_scale_factor_sigma, 150e-6);
  EXPECT_DOUBLE_EQ(m.accel_bias_sigma_m_per_s2, 0.0098);
  EXPECT_DOUBLE_EQ(m.accel_bias_time_constant_s, 3600.0);
  EXPECT_DOUBLE_EQ(m.accel_vrw_m_per_s_per_sqrt_s, 0.0095);
  EXPECT_DOUBLE_EQ(m.accel_scale_factor_sigma, 300e-6);
}

TEST(InsImuModel, H764gPresetIsTable41InSI) {
  const ImuErrorModel m = load_imu_preset(kConfigDir + "/imu/h764g.yaml");
  EXPECT_EQ(m.name, "H764-G");
  EXPECT_DOUBLE_EQ(m.sample_interval_s, 3.906e-3);
  EXPECT_NEAR(m.gyro_bias_sigma_rad_per_s, 0.0015 * kPi / 180.0 / 3600.0, 1e-20);
  EXPECT_DOUBLE_EQ(m.gyro_bias_time_constant_s, 3600.0);
  EXPECT_NEAR(m.gyro_arw_rad_per_sqrt_s, 0.002 * kPi / 180.0 / 60.0, 1e-20);
  EXPECT_DOUBLE_EQ(m.gyro_scale_factor_sigma, 5e-6);
  EXPECT_DOUBLE_EQ(m.accel_bias_sigma_m_per_s2, 2.45e-4);
  EXPECT_DOUBLE_EQ(m.accel_bias_time_constant_s, 3600.0);
  EXPECT_DOUBLE_EQ(m.accel_vrw_m_per_s_per_sqrt_s, 0.0143 / 60.0);
  EXPECT_DOUBLE_EQ(m.accel_scale_factor_sigma, 100e-6);
}

TEST(InsImuModel, ContinuousNoiseDensitiesForTheFilter) {
  const ImuErrorModel m = load_imu_preset(kConfigDir + "/imu/hg1700.yaml");
  EXPECT_DOUBLE_EQ(m.gyro_noise_psd(), m.gyro_arw_rad_per_sqrt_s * m.gyro_arw_rad_per_sqrt_s);
  EXPECT_DOUBLE_EQ(m.accel_noise_psd(), 0.0095 * 0.0095);
  // 2 sigma^2 / tau: the PSD whose Gauss-Markov process has stationary variance sigma^2.
  EXPECT_DOUBLE_EQ(m.gyro_bias_driving_psd(), 2.0 * std::pow(4.84813681109536e-6, 2) / 3600.0);
  EXPECT_DOUBLE_EQ(m.accel_bias_driving_psd(), 2.0 * 0.0098 * 0.0098 / 3600.0);
  const ImuErrorModel ideal = ImuErrorModel::ideal(0.01);
  EXPECT_EQ(ideal.gyro_noise_psd() + ideal.accel_noise_psd() + ideal.gyro_bias_driving_psd() +
                ideal.accel_bias_driving_psd(),
            0.0);
}

TEST(InsImuModel, FindsPresetsByNameAndTakesPathsAsGiven) {
  ::unsetenv("PRENAV_CONFIG_DIR");
  EXPECT_EQ(find_imu_preset("hg1700", {"/nonexistent", kConfigDir}),
            kConfigDir + "/imu/hg1700.yaml");
  EXPECT_EQ(load_imu_preset(find_imu_preset("h764g", {kConfigDir})).name, "H764-G");
  EXPECT_EQ(find_imu_preset("some/dir/grade.yaml", {kConfigDir}), "some/dir/grade.yaml");
  try {
    find_imu_preset("hg1701", {kConfigDir});
    FAIL() << "an unknown preset must throw";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("hg1701"), std::string::npos) << what;
    EXPECT_NE(what.find(kConfigDir + "/imu/hg1701.yaml"), std::string::npos) << what;
    EXPECT_NE(what.find("h764g, hg1700"), std::string::npos) << what;  // what is available
  }
}

TEST(InsImuModel, UserGradeInConfigDirNeedsNoRecompile) {
  // $PRENAV_CONFIG_DIR is searched before the given directories.
  const auto dir = std::filesystem::path(PRENAV_BINARY_DIR) / "ins_imu_model_test_config";
  std::filesystem::create_directories(dir / "imu");
  std::ofstream(dir / "imu" / "hg1700.yaml") << preset_text("name", "name: my-hg1700");
  ::setenv("PRENAV_CONFIG_DIR", dir.c_str(), 1);
  const std::string found = find_imu_preset("hg1700", {kConfigDir});
  ::unsetenv("PRENAV_CONFIG_DIR");
  EXPECT_EQ(found, (dir / "imu" / "hg1700.yaml").string());
  EXPECT_EQ(load_imu_preset(found).name, "my-hg1700");
}

// Expect a ConfigError whose message carries "<file>:<line>: <key>" and whose fields agree.
void expect_refused(const std::string& text, int line, const std::string& key,
                    const std::string& reason) {
  try {
    imu_model_from_config(io::ConfigNode::load_string(text, "grade.yaml"));
    FAIL() << "accepted a preset that should fail at " << key;
  } catch (const io::ConfigError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.file(), "grade.yaml");
    EXPECT_EQ(e.line(), line) << what;
    EXPECT_EQ(e.key(), key) << what;
    EXPECT_NE(what.find("grade.yaml:" + std::to_string(line) + ": " + key), std::string::npos)
        << what;
    EXPECT_TRUE(std::regex_search(what, std::regex(reason))) << what;
  }
}

TEST(InsImuModel, ValidPresetTextLoads) {
  EXPECT_EQ(imu_model_from_config(io::ConfigNode::load_string(preset_text(), "grade.yaml")).name,
            "test-grade");
}

TEST(InsImuModel, RefusesMissingKey) {
  // A missing key is reported at the mapping (line 1), naming the key.
  expect_refused(preset_text("arw_deg_per_sqrt_hr"), 1, "arw_deg_per_sqrt_hr", "missing");
}

TEST(InsImuModel, RefusesWrongType) {
  expect_refused(preset_text("vrw_m_per_s_per_sqrt_hr", "vrw_m_per_s_per_sqrt_hr: fast"), 9,
                 "vrw_m_per_s_per_sqrt_hr", "number");
  expect_refused(preset_text("gyro_scale_factor_sigma_ppm", "gyro_scale_factor_sigma_ppm: [1, 2]"),
                 6, "gyro_scale_factor_sigma_ppm", "number");
}

TEST(InsImuModel, RefusesNegativeSigmaAndNonPositiveTimes) {
  expect_refused(preset_text("gyro_bias_sigma_deg_per_hr", "gyro_bias_sigma_deg_per_hr: -1"), 3,
                 "gyro_bias_sigma_deg_per_hr", ">= 0");
  expect_refused(preset_text("accel_bias_sigma_m_per_s2", "accel_bias_sigma_m_per_s2: -0.1"), 7,
                 "accel_bias_sigma_m_per_s2", ">= 0");
  expect_refused(preset_text("accel_bias_time_constant_hr", "accel_bias_time_constant_hr: 0"), 8,
                 "accel_bias_time_constant_hr", "> 0");
  expect_refused(preset_text("sample_interval_ms", "sample_interval_ms: -10"), 2,
                 "sample_interval_ms", "> 0");
}

TEST(InsImuModel, RefusesUnknownKeyWithSuggestion) {
  expect_refused(preset_text() + "arw_deg_per_sqrt_hour: 0.3\n", 11, "arw_deg_per_sqrt_hour",
                 "unknown key.*arw_deg_per_sqrt_hr");
}

TEST(InsImuModel, ErrorInPresetFileNamesThePath) {
  const auto path =
      std::filesystem::path(PRENAV_BINARY_DIR) / "ins_imu_model_test_negative_sigma.yaml";
  std::ofstream(path) << preset_text("arw_deg_per_sqrt_hr", "arw_deg_per_sqrt_hr: -0.3");
  try {
    load_imu_preset(path.string());
    FAIL() << "accepted a negative ARW";
  } catch (const io::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string() + ":5: arw_deg_per_sqrt_hr"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace prenav::ins
