// Config validation across every YAML reader of the project (issue 8.1): an unknown key (with
// the nearest valid key suggested), a missing key, a wrong type and an out-of-range or
// unphysical value each give one io::ConfigError naming file:line and the key path.
//
// Line numbers are those of the texts below (1-based; a key's line is the line its name is
// on).
#include <prenav/dynamics/config.hpp>
#include <prenav/filter/config.hpp>
#include <prenav/ins/imu_model.hpp>
#include <prenav/io/config.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/render/camera.hpp>
#include <prenav/sim/scenario.hpp>
#include <prenav/update/image_update.hpp>
#include <prenav/vision/metrics.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>

namespace prenav {
namespace {

namespace fs = std::filesystem;
using io::ConfigError;
using io::ConfigNode;

// Runs `read`, which must throw exactly one ConfigError located at file:line and key path,
// whose message contains `what`.
void expect_error(const std::function<void()>& read, const std::string& file, int line,
                  const std::string& key, const std::string& what) {
  try {
    read();
    ADD_FAILURE() << "no ConfigError; expected " << file << ":" << line << ": " << key;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), file) << e.what();
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.key(), key) << e.what();
    const std::string msg = e.what();
    EXPECT_NE(msg.find(what), std::string::npos) << msg << "\n  lacks: " << what;
    // One message, located: "file:line: key: ..." ("file: ..." where no line applies).
    const std::string at = line > 0 ? file + ":" + std::to_string(line) : file;
    EXPECT_EQ(msg.rfind(key.empty() ? at + ": " : at + ": " + key, 0), 0u) << msg;
  }
}

ConfigNode parse(const std::string& text, const std::string& name = "t.yaml") {
  return ConfigNode::load_string(text, name);
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
  const std::size_t at = s.find(from);
  if (at == std::string::npos) throw std::logic_error("test text lacks '" + from + "'");
  return s.replace(at, from.size(), to);
}

// ---- io::ConfigNode itself ------------------------------------------------------------

TEST(IoValidation, SyntaxErrorNamesTheLine) {
  expect_error([] { parse("a: 1\nb: [1, 2\nc: 3\n"); }, "t.yaml", 3, "", "YAML syntax error");
}

TEST(IoValidation, TopLevelMustBeAMapping) {
  expect_error([] { parse("- 1\n- 2\n"); }, "t.yaml", 1, "", "must be a mapping");
}

TEST(IoValidation, MissingFileIsAConfigError) {
  expect_error([] { ConfigNode::load_file("/nonexistent/prenav.yaml"); },
               "/nonexistent/prenav.yaml", 0, "", "cannot open");
}

TEST(IoValidation, NestedKeyPathAndLine) {
  const ConfigNode root = parse("outer:\n  inner:\n    x: abc\n");
  expect_error([&] { root.child("outer").child("inner").get_double("x"); }, "t.yaml", 3,
               "outer.inner.x", "expected a number, got 'abc'");
}

TEST(IoValidation, NonFiniteNumbersAreRefused) {
  const ConfigNode root = parse("a: .inf\nb: .nan\nc: [1, .inf, 2]\n");
  expect_error([&] { root.get_double("a"); }, "t.yaml", 1, "a", "finite");
  expect_error([&] { root.get_double("b"); }, "t.yaml", 2, "b", "finite");
  expect_error([&] { root.get_vec3("c"); }, "t.yaml", 3, "c", "element 1 must be finite");
}

TEST(IoValidation, SequenceWhereAScalarBelongs) {
  const ConfigNode root = parse("a: [1, 2]\nb: {c: 1}\n");
  expect_error([&] { root.get_double("a"); }, "t.yaml", 1, "a", "got a sequence");
  expect_error([&] { root.get_int("b"); }, "t.yaml", 2, "b", "got a mapping");
}

TEST(IoValidation, UnknownKeySuggestsTheNearestRead) {
  const ConfigNode root = parse("alpha: 1\nbeta: 2\nbetta_gamma: 3\n");
  (void)root.get_double("alpha");
  (void)root.get_double("beta");
  (void)root.get_double_or("beta_gamma", 0.0);  // optional, absent: still a known key
  expect_error([&] { root.finish(); }, "t.yaml", 3, "betta_gamma",
               "unknown key (did you mean 'beta_gamma'?)");
}

TEST(IoValidation, UnknownKeyFarFromEveryValidOneHasNoSuggestion) {
  const ConfigNode root = parse("alpha: 1\nzzzzzzzzzz: 2\n");
  (void)root.get_double("alpha");
  try {
    root.finish();
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "t.yaml:2: zzzzzzzzzz: unknown key");
  }
}

// io/config.cpp: keys() and line_of() convert each key with as<std::string>(), which throws
// YAML::TypedBadConversion (not a ConfigError) for a sequence or mapping used as a key
// ("? [a, b]\n: 1"). Found by fuzz_config. Fix: in keys()/line_of()/has(), skip or refuse
// non-scalar keys with fail(...) ("keys must be plain words").
TEST(IoValidation, ComplexKeyIsAConfigError) {
  expect_error(
      [] {
        const ConfigNode root = parse("a: 1\n? [x, y]\n: 2\n");
        (void)root.get_double("a");
        root.finish();
      },
      "t.yaml", 2, "", "key");
}

// io/config.cpp: a key given twice is silently read once (yaml-cpp keeps both). A user who
// appends an override at the end of a file gets the first value. Fix: in load_string, walk
// the tree and refuse duplicate keys in any mapping (fail at the second one's line).
TEST(IoValidation, DuplicateKeyIsRefused) {
  expect_error([] { parse("a: 1\nb: 2\na: 3\n"); }, "t.yaml", 3, "a", "duplicate");
}

// ---- ins: IMU presets -------------------------------------------------------------------

const std::string kImu =
    "name: HG-1700\n"                       // 1
    "sample_interval_ms: 10.0\n"            // 2
    "gyro_bias_sigma_deg_per_hr: 1.0\n"     // 3
    "gyro_bias_time_constant_hr: 1.0\n"     // 4
    "arw_deg_per_sqrt_hr: 0.3\n"            // 5
    "gyro_scale_factor_sigma_ppm: 150\n"    // 6
    "accel_bias_sigma_m_per_s2: 0.0098\n"   // 7
    "accel_bias_time_constant_hr: 1.0\n"    // 8
    "vrw_m_per_s_per_sqrt_hr: 0.57\n"       // 9
    "accel_scale_factor_sigma_ppm: 300\n";  // 10

TEST(IoValidation, ImuPresetUnknownKey) {
  EXPECT_EQ(ins::imu_model_from_config(parse(kImu, "imu.yaml")).name, "HG-1700");
  expect_error(
      [] { ins::imu_model_from_config(parse(kImu + "arw_deg_per_sqrt_h: 1\n", "imu.yaml")); },
      "imu.yaml", 11, "arw_deg_per_sqrt_h", "did you mean 'arw_deg_per_sqrt_hr'?");
}

TEST(IoValidation, ImuPresetMissingKey) {
  expect_error(
      [] {
        ins::imu_model_from_config(
            parse(replace(kImu, "vrw_m_per_s_per_sqrt_hr: 0.57\n", ""), "imu.yaml"));
      },
      "imu.yaml", 1, "vrw_m_per_s_per_sqrt_hr", "missing required key");
}

TEST(IoValidation, ImuPresetWrongType) {
  expect_error(
      [] {
        ins::imu_model_from_config(parse(
            replace(kImu, "arw_deg_per_sqrt_hr: 0.3", "arw_deg_per_sqrt_hr: low"), "imu.yaml"));
      },
      "imu.yaml", 5, "arw_deg_per_sqrt_hr", "expected a number, got 'low'");
}

TEST(IoValidation, ImuPresetOutOfRange) {
  expect_error(
      [] {
        ins::imu_model_from_config(parse(
            replace(kImu, "gyro_bias_sigma_deg_per_hr: 1.0", "gyro_bias_sigma_deg_per_hr: -1"),
            "imu.yaml"));
      },
      "imu.yaml", 3, "gyro_bias_sigma_deg_per_hr", "must be >= 0, got -1");
  expect_error(
      [] {
        ins::imu_model_from_config(
            parse(replace(kImu, "sample_interval_ms: 10.0", "sample_interval_ms: 0"), "imu.yaml"));
      },
      "imu.yaml", 2, "sample_interval_ms", "must be > 0");
}

// ---- filter -------------------------------------------------------------------------------

const std::string kFilter =
    "filter:\n"                                  // 1
    "  filter_rate_hz: 10\n"                     // 2
    "  imu_preset: hg1700\n"                     // 3
    "  camera:\n"                                // 4
    "    lever_arm_W_m: [5.0, 0.0, 0.3]\n"       // 5
    "    boresight_rpy_deg: [0.0, 28.0, 0.0]\n"  // 6
    "  lead_model:\n"                            // 7
    "    vx_ref_m_per_s: 0\n"                    // 8
    "    tau_vx_s: 60\n"                         // 9
    "    sigma_vx_m_per_s: 0.5\n"                // 10
    "    psd_vy_m2_per_s3: 2.5e-3\n"             // 11
    "    psd_vz_m2_per_s3: 2.5e-3\n"             // 12
    "    tau_roll_s: 10\n"                       // 13
    "    sigma_roll_deg: 0.5\n"                  // 14
    "    tau_pitch_s: 10\n"                      // 15
    "    sigma_pitch_deg: 0.3\n"                 // 16
    "    g_m_per_s2: 9.80665\n"                  // 17
    "  initial_uncertainty:\n"                   // 18
    "    position_m: 5.0\n"                      // 19
    "    velocity_m_per_s: 0.1\n"                // 20
    "    roll_pitch_deg: 1.0\n"                  // 21
    "    heading_deg: 5.0\n"                     // 22
    "  integrity:\n"                             // 23
    "    gate_nis: 22.46\n"                      // 24
    "    reacquire_after: 5\n"                   // 25
    "    reacquire_inflation: 4.0\n"             // 26
    "    max_inflation: 100.0\n";                // 27

filter::FilterConfig load_filter(const std::string& text) {
  return filter::load_filter_config(parse(text, "f.yaml").child("filter"),
                                    {PRENAV_SOURCE_DIR "/config"});
}

TEST(IoValidation, FilterConfigValidTextLoads) {
  const filter::FilterConfig c = load_filter(kFilter);
  EXPECT_EQ(c.imu.name, "HG-1700");
  EXPECT_DOUBLE_EQ(c.integrity.gate_nis, 22.46);
  EXPECT_EQ(c.integrity.reacquire_after, 5);
}

TEST(IoValidation, FilterConfigFileMatchesIntegrityDefaults) {
  const filter::FilterConfig c =
      filter::load_filter_config_file(PRENAV_SOURCE_DIR "/config/filter.yaml");
  const filter::IntegrityConfig d;
  EXPECT_DOUBLE_EQ(c.integrity.gate_nis, d.gate_nis);
  EXPECT_EQ(c.integrity.reacquire_after, d.reacquire_after);
  EXPECT_DOUBLE_EQ(c.integrity.reacquire_inflation, d.reacquire_inflation);
  EXPECT_DOUBLE_EQ(c.integrity.max_inflation, d.max_inflation);
}

TEST(IoValidation, FilterConfigIntegrityIsOptionalButNotMisspellable) {
  const std::string without = kFilter.substr(0, kFilter.find("  integrity:\n"));
  EXPECT_DOUBLE_EQ(load_filter(without).integrity.gate_nis, filter::IntegrityConfig{}.gate_nis);
  expect_error([&] { load_filter(replace(kFilter, "  integrity:", "  integrty:")); }, "f.yaml", 23,
               "filter.integrty", "did you mean 'integrity'?");
}

TEST(IoValidation, FilterConfigUnknownKey) {
  // A misspelt duplicate of a key: the extra line (14) is refused with the suggestion.
  expect_error(
      [] {
        load_filter(
            replace(kFilter, "    tau_roll_s: 10\n", "    tau_roll_s: 10\n    tau_rol_s: 5\n"));
      },
      "f.yaml", 14, "filter.lead_model.tau_rol_s", "did you mean 'tau_roll_s'?");
  // Renaming a required key is reported as the missing key, at its mapping's first line.
  expect_error([] { load_filter(replace(kFilter, "    tau_roll_s: 10", "    tau_rol_s: 10")); },
               "f.yaml", 8, "filter.lead_model.tau_roll_s", "missing required key");
}

TEST(IoValidation, FilterConfigMissingKey) {
  expect_error([] { load_filter(replace(kFilter, "    heading_deg: 5.0\n", "")); }, "f.yaml", 19,
               "filter.initial_uncertainty.heading_deg", "missing required key");
  expect_error([] { load_filter(replace(kFilter, "    gate_nis: 22.46\n", "")); }, "f.yaml", 24,
               "filter.integrity.gate_nis", "missing required key");
}

TEST(IoValidation, FilterConfigWrongType) {
  expect_error([] { load_filter(replace(kFilter, "[5.0, 0.0, 0.3]", "5.0")); }, "f.yaml", 5,
               "filter.camera.lever_arm_W_m", "expected a sequence of 3 numbers");
  expect_error([] { load_filter(replace(kFilter, "reacquire_after: 5", "reacquire_after: 2.5")); },
               "f.yaml", 25, "filter.integrity.reacquire_after", "expected an integer");
}

TEST(IoValidation, FilterConfigOutOfRangeAndUnphysical) {
  expect_error([] { load_filter(replace(kFilter, "tau_vx_s: 60", "tau_vx_s: -1")); }, "f.yaml", 9,
               "filter.lead_model.tau_vx_s", "must be > 0, got -1");
  // Gravity of another planet, or g in ft/s^2.
  expect_error([] { load_filter(replace(kFilter, "g_m_per_s2: 9.80665", "g_m_per_s2: 32.17")); },
               "f.yaml", 17, "filter.lead_model.g_m_per_s2", "must be in [9.7, 9.9]");
  // A lever arm in millimetres.
  expect_error([] { load_filter(replace(kFilter, "[5.0, 0.0, 0.3]", "[5000, 0, 300]")); }, "f.yaml",
               5, "filter.camera.lever_arm_W_m", "within +/-100 m");
  // The HG-1700 preset samples at 100 Hz.
  expect_error([] { load_filter(replace(kFilter, "filter_rate_hz: 10", "filter_rate_hz: 200")); },
               "f.yaml", 2, "filter.filter_rate_hz", "must not exceed the IMU rate");
  expect_error([] { load_filter(replace(kFilter, "gate_nis: 22.46", "gate_nis: 3")); }, "f.yaml",
               24, "filter.integrity.gate_nis", "must be in [6, 1000000]");
  expect_error([] { load_filter(replace(kFilter, "reacquire_after: 5", "reacquire_after: 0")); },
               "f.yaml", 25, "filter.integrity.reacquire_after", "must be in [1, 10000]");
  expect_error(
      [] { load_filter(replace(kFilter, "reacquire_inflation: 4.0", "reacquire_inflation: 0.5")); },
      "f.yaml", 26, "filter.integrity.reacquire_inflation", "must be in [1, 10000]");
  expect_error([] { load_filter(replace(kFilter, "max_inflation: 100.0", "max_inflation: 2")); },
               "f.yaml", 27, "filter.integrity.max_inflation", "must be >= reacquire_inflation");
}

TEST(IoValidation, FilterConfigUnknownImuPresetIsLocated) {
  expect_error([] { load_filter(replace(kFilter, "imu_preset: hg1700", "imu_preset: hg170")); },
               "f.yaml", 3, "filter.imu_preset", "IMU preset 'hg170' not found");
}

// ---- render: camera intrinsics and renderer ------------------------------------------------

const std::string kRenderer =
    "camera:\n"           // 1
    "  fx_px: 686.2\n"    // 2
    "  fy_px: 686.2\n"    // 3
    "  cx_px: 319.5\n"    // 4
    "  cy_px: 255.5\n"    // 5
    "  width_px: 640\n"   // 6
    "  height_px: 512\n"  // 7
    "downscale: 1\n"      // 8
    "platform: auto\n"    // 9
    "near_m: 1.0\n"       // 10
    "far_m: 500.0\n"      // 11
    "max_tiles: 64\n";    // 12

render::RendererConfig load_renderer(const std::string& text) {
  return render::RendererConfig::from_config(parse(text, "r.yaml"));
}

TEST(IoValidation, RendererConfigUnknownKey) {
  EXPECT_EQ(load_renderer(kRenderer).camera.width, 640);
  expect_error(
      [] { load_renderer(replace(kRenderer, "cx_px: 319.5\n", "cx_px: 319.5\n  cx_pz: 1\n")); },
      "r.yaml", 5, "camera.cx_pz", "did you mean 'cx_px'?");
  expect_error([] { load_renderer(kRenderer + "max_tile: 3\n"); }, "r.yaml", 13, "max_tile",
               "did you mean 'max_tiles'?");
}

TEST(IoValidation, RendererConfigMissingKey) {
  expect_error([] { load_renderer(replace(kRenderer, "  height_px: 512\n", "")); }, "r.yaml", 2,
               "camera.height_px", "missing required key");
}

TEST(IoValidation, RendererConfigWrongType) {
  expect_error([] { load_renderer(replace(kRenderer, "width_px: 640", "width_px: 640.5")); },
               "r.yaml", 6, "camera.width_px", "expected an integer");
  expect_error([] { load_renderer(replace(kRenderer, "platform: auto", "platform: gpu")); },
               "r.yaml", 9, "platform", "must be one of auto, surfaceless, device");
}

TEST(IoValidation, RendererConfigOutOfRange) {
  expect_error([] { load_renderer(replace(kRenderer, "width_px: 640", "width_px: -640")); },
               "r.yaml", 6, "camera.width_px", "must be > 0");
  expect_error([] { load_renderer(replace(kRenderer, "far_m: 500.0", "far_m: 0.5")); }, "r.yaml",
               11, "far_m", "must be > near_m");
  expect_error([] { load_renderer(replace(kRenderer, "downscale: 1", "downscale: 0")); }, "r.yaml",
               8, "downscale", "must be >= 1");
}

// Issue 21 N11: sizes the renderer cannot draw are refused when read, located, with the
// limit, instead of failing at run time with exit 1 and no file:line.
TEST(IoValidation, RendererSizesBeyondWhatTheRendererCanDrawAreRefusedWhenRead) {
  expect_error([] { load_renderer(replace(kRenderer, "width_px: 640", "width_px: 1000000")); },
               "r.yaml", 6, "camera.width_px", "must be at most 16384");
  expect_error([] { load_renderer(replace(kRenderer, "height_px: 512", "height_px: 16385")); },
               "r.yaml", 7, "camera.height_px", "must be at most 16384");
  expect_error([] { load_renderer(replace(kRenderer, "max_tiles: 64", "max_tiles: 10000")); },
               "r.yaml", 12, "max_tiles", "must be 1..256");
  // Each side within the limit, but the atlas too large: 256 tiles of 640x512.
  expect_error([] { load_renderer(replace(kRenderer, "max_tiles: 64", "max_tiles: 256")); },
               "r.yaml", 12, "max_tiles", "make an atlas of 83886080 px, more than");
  expect_error([] { load_renderer(replace(kRenderer, "downscale: 1", "downscale: 600")); },
               "r.yaml", 8, "downscale", "must be at most the camera's 640x512 px");
  // The limits themselves are accepted.
  const render::RendererConfig c =
      load_renderer(replace(replace(replace(kRenderer, "width_px: 640", "width_px: 16384"),
                                    "max_tiles: 64", "max_tiles: 1"),
                            "height_px: 512", "height_px: 4096"));
  EXPECT_EQ(c.camera.width, 16384);
  EXPECT_EQ(load_renderer(replace(kRenderer, "max_tiles: 64", "max_tiles: 204")).max_tiles, 204);
}

// Optional keys are read through has(): finish() must know them as valid names to suggest
// one for a misspelling, and still refuse the misspelt key.
TEST(IoValidation, RendererConfigMisspeltOptionalKeyIsSuggested) {
  expect_error([] { load_renderer(kRenderer + "grazing_darkenin: 0.3\n"); }, "r.yaml", 13,
               "grazing_darkenin", "did you mean 'grazing_darkening'?");
}

// has() alone does not make a key acceptable: a key asked about but never read is refused.
TEST(IoValidation, KeyAskedAboutButNotReadIsRefused) {
  const io::ConfigNode n = parse("a: 1\nb: 2\n", "k.yaml");
  EXPECT_TRUE(n.has("b"));
  EXPECT_EQ(n.get_int("a"), 1);
  expect_error([&] { n.finish(); }, "k.yaml", 2, "b", "unknown key");
}

// ---- vision: metric ------------------------------------------------------------------------

TEST(IoValidation, MetricConfigCases) {
  const auto load = [](const std::string& t) {
    return vision::MetricConfig::from_config(parse(t, "m.yaml"));
  };
  EXPECT_EQ(load("metric: gradient\n").metric, vision::Metric::kGradient);
  expect_error([&] { load("metric: gradiant\n"); }, "m.yaml", 1, "metric",
               "must be one of ssd, gradient, gradient_threshold");
  expect_error([&] { load("metric: ssd\nblur_sigma_px: -1\n"); }, "m.yaml", 2, "blur_sigma_px",
               "must be >= 0");
  expect_error([&] { load("metric: ssd\nmin_stddev: none\n"); }, "m.yaml", 2, "min_stddev",
               "expected a number");
  expect_error([&] { load("metric: ssd\nmetrc: ssd\n"); }, "m.yaml", 2, "metrc",
               "did you mean 'metric'?");
}

// ---- update ----------------------------------------------------------------------------------

TEST(IoValidation, UpdateConfigCases) {
  const auto load = [](const std::string& t) {
    return update::UpdateConfig::from_config(parse(t, "u.yaml").child("update"));
  };
  const ConfigNode file = ConfigNode::load_file(PRENAV_SOURCE_DIR "/config/update.yaml");
  EXPECT_NO_THROW(update::UpdateConfig::from_config(file.child("update")));
  expect_error([&] { load("update:\n  search: newton\n"); }, "u.yaml", 2, "update.search",
               "must be one of thesis, gauss_newton, sigma_point");
  expect_error([&] { load("update:\n  serch: thesis\n"); }, "u.yaml", 2, "update.serch",
               "did you mean 'search'?");
  expect_error([&] { load("update:\n  min_correlation: 2\n"); }, "u.yaml", 2,
               "update.min_correlation", "must be in [-1, 1]");
  expect_error([&] { load("update:\n  thesis:\n    fine_fraction: many\n"); }, "u.yaml", 3,
               "update.thesis.fine_fraction", "expected a number");
  expect_error(
      [&] { load("update:\n  gauss_newton:\n    levels: 3\n    max_iterations: [1, 2]\n"); },
      "u.yaml", 4, "update.gauss_newton.max_iterations", "expected a sequence of 3");
  expect_error([&] { load("update:\n  r_floor:\n    sigma_position_m: [0.01, 0, 0.01]\n"); },
               "u.yaml", 3, "update.r_floor.sigma_position_m", "every component must be > 0");
}

// Integer keys (iteration counts, downscales, levels) refuse a fractional value instead of
// truncating it.
TEST(IoValidation, UpdateConfigFractionalIterationCountIsRefused) {
  expect_error(
      [] {
        update::UpdateConfig::from_config(
            parse("update:\n  thesis:\n    max_iterations: 2.5\n", "u.yaml").child("update"));
      },
      "u.yaml", 3, "update.thesis.max_iterations", "integer");
}

// ---- dynamics: trajectory and formation --------------------------------------------------

TEST(IoValidation, TrajectoryAndFormationCases) {
  const std::string traj =
      "trajectory:\n  type: straight_level\n  lat_deg: 39.8\n  lon_deg: -84.0\n  alt_m: 6000\n"
      "  heading_deg: 90\n  speed_m_per_s: 200\n";
  const auto load = [](const std::string& t) {
    return dynamics::read_level_flight_config(parse(t, "d.yaml").child("trajectory"));
  };
  EXPECT_NO_THROW(load(traj));
  expect_error([&] { load(replace(traj, "lat_deg: 39.8", "lat_deg: 95")); }, "d.yaml", 3,
               "trajectory.lat_deg", "must be in [-89, 89]");
  expect_error([&] { load(replace(traj, "straight_level", "straight")); }, "d.yaml", 2,
               "trajectory.type", "must be one of straight_level, level_turn");
  expect_error([&] { load(replace(traj, "  alt_m: 6000\n", "")); }, "d.yaml", 2, "trajectory.alt_m",
               "missing required key");
  expect_error([&] { load(traj + "  duration: 10\n"); }, "d.yaml", 8, "trajectory.duration",
               "did you mean 'duration_s'?");
  expect_error([&] { load(replace(traj, "speed_m_per_s: 200", "speed_m_per_s: fast")); }, "d.yaml",
               7, "trajectory.speed_m_per_s", "expected a number");
  expect_error(
      [] {
        dynamics::read_formation_config(
            parse("formation:\n  mode: transition\n  t_start_s: 1\n  duration_s: 5\n"
                  "  from: contact\n  to: contact\n",
                  "d.yaml")
                .child("formation"));
      },
      "d.yaml", 6, "formation.to", "from == to");
}

// ---- sim: a scenario file (the filter inside it keeps the scenario's file:line) -----------

TEST(IoValidation, ScenarioFileLocatesNestedErrors) {
  const fs::path dir = fs::path(PRENAV_BINARY_DIR) / "test_output" / "io_validation";
  fs::create_directories(dir);
  std::ifstream in(PRENAV_SOURCE_DIR "/config/scenarios/precontact_nav.yaml");
  std::stringstream text;
  text << in.rdbuf();
  const std::string good = text.str();
  ASSERT_NE(good.find("    tau_vx_s: 60"), std::string::npos);
  int line = 1;
  for (std::size_t i = 0; i < good.find("    tau_vx_s: 60"); ++i) line += good[i] == '\n';
  const fs::path path = dir / "bad_scenario.yaml";
  {
    std::ofstream out(path);
    out << replace(good, "    tau_vx_s: 60", "    tau_vx_s: 0");
  }
  // The scenario resolves models relative to its own folder: give it the real config dirs.
  expect_error([&] { sim::read_scenario(path.string(), {PRENAV_SOURCE_DIR "/config"}); },
               path.string(), line, "filter.lead_model.tau_vx_s", "must be > 0");
}

// ---- io: dataset sensor descriptions --------------------------------------------------------

TEST(IoValidation, DatasetSensorYamlErrorIsLocated) {
  const fs::path dir = fs::path(PRENAV_BINARY_DIR) / "test_output" / "io_validation_dataset";
  fs::remove_all(dir);
  fs::create_directories(dir / "imu0");
  std::ofstream(dir / "imu0/sensor.yaml") << "sensor_type: imu\nrate_hz: -100\n";
  std::ofstream(dir / "imu0/data.csv") << "#timestamp\n1,0,0,0,0,0,0\n";
  try {
    (void)io::load_dataset(dir.string());
    ADD_FAILURE() << "no error";
  } catch (const io::DatasetError& e) {
    EXPECT_EQ(e.issue().file, (dir / "imu0/sensor.yaml").string());
    EXPECT_EQ(e.issue().line, 2);
    EXPECT_NE(std::string(e.what()).find("rate_hz: must be > 0"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace prenav
