// The ASL/EuRoC dataset files (issue 7): what DatasetWriter writes reads back as the very
// numbers written, the replay's IMU samples are the writer's, TUM lines are exact, and every
// kind of bad input gives a message with file and line under both policies (fail: the data stop
// before the bad record; skip: it is dropped and counted).
#include <prenav/geo/rotation.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/io/dataset_writer.hpp>
#include <prenav/io/tum.hpp>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

namespace prenav::io {
namespace {

namespace fs = std::filesystem;

constexpr int kImu = 50;                         // samples at 100 Hz
constexpr int kImages = 4;                       // frames at 10 Hz
constexpr std::int64_t kT0 = 1'000'000'000'000;  // 1000 s, in ns

fs::path fresh(const std::string& name) {
  const fs::path d = fs::path(PRENAV_BINARY_DIR) / "test_output" / "dataset" / name;
  fs::remove_all(d);
  return d;
}

CameraSensorInfo small_camera() {
  CameraSensorInfo c;
  c.rate_hz = 10.0;
  c.intrinsics = render::CameraIntrinsics{40.0, 40.0, 15.5, 11.5, 32, 24};
  c.mount = filter::CameraMount::from_boresight_rpy(geo::Vec3(5.0, 0.1, 0.3),
                                                    geo::Vec3(0.01, 0.4886921905584123, -0.02));
  return c;
}

filter::NominalState odd_state() {
  filter::NominalState x;
  x.wing.t_s = io::to_s(kT0);
  x.wing.C_b_e = geo::euler_to_dcm(geo::Vec3(0.1, -0.2, 2.9));
  x.wing.v_eb_e = geo::Vec3(1.0 / 3.0, -200.0 / 7.0, 1e-7);
  x.wing.p_eb_e = geo::Vec3(618234.123456789, -4870000.987654321, 4065000.0 / 3.0);
  x.accel_bias_b = geo::Vec3(1e-3 / 3.0, 0.0, -2e-4);
  x.gyro_bias_b = geo::Vec3(1e-7 / 7.0, 3e-8, 0.0);
  x.lead.t_s = x.wing.t_s;
  x.lead.p_L_e = x.wing.p_eb_e + geo::Vec3(10.0 / 3.0, 1.0, -2.0);
  x.lead.v_L_L = geo::Vec3(200.0 + 1.0 / 9.0, 0.0, 0.0);
  x.lead.rpy_rad = geo::Vec3(0.0, 0.01, 3.0);
  return x;
}

struct Written {
  std::vector<ins::ImuSample> samples;  // as write_imu returned them
  filter::NominalState initial;
  filter::Mat24 P0;
};

// A small dataset: initial state, 50 IMU samples of random rates, 4 frames, truth at 10 Hz.
Written write_small(const fs::path& dir, bool camera = true) {
  ImuSensorInfo imu;
  imu.rate_hz = 100.0;
  imu.preset = "hg1700";
  imu.gyroscope_noise_density = 8.7e-5;
  DatasetWriter w(dir.string(), imu,
                  camera ? std::optional<CameraSensorInfo>(small_camera()) : std::nullopt);
  Written out;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  out.P0 = filter::Mat24::Identity();
  for (int i = 0; i < 24; ++i) {
    for (int j = 0; j <= i; ++j) {
      const double v = (i == j ? 2.0 : 0.1) * (1.0 + 0.01 * n(rng));
      out.P0(i, j) = out.P0(j, i) = v;
    }
  }
  out.initial = w.write_initial_state(odd_state(), &out.P0);
  for (int k = 1; k <= kImu; ++k) {
    const double t = odd_state().wing.t_s + k * 0.01;
    ins::ImuSample s = ins::ImuSample::from_rates(t, 0.01, geo::Vec3(n(rng), n(rng), n(rng)) * 1e-2,
                                                  geo::Vec3(n(rng), n(rng), -9.8 + n(rng)));
    out.samples.push_back(w.write_imu(s));
    if (k % 10 == 0) {
      BodyState wing, lead;
      wing.nav = odd_state().wing;
      wing.nav.p_eb_e += geo::Vec3::Constant(k);
      wing.gyro_bias_rad_per_s = geo::Vec3(1e-6, 2e-6, 3e-6);
      lead.nav = wing.nav;
      lead.nav.p_eb_e += geo::Vec3(30.0, 0.0, 0.0);
      w.write_truth(t, wing, lead);
      if (camera && k / 10 <= kImages) {
        cv::Mat frame(24, 32, CV_8UC1, cv::Scalar(k));
        w.write_image(t, frame);
      }
    }
  }
  w.close();
  return out;
}

std::vector<std::string> lines_of(const fs::path& p) {
  std::ifstream f(p);
  std::vector<std::string> v;
  std::string l;
  while (std::getline(f, l)) v.push_back(l);
  return v;
}

// Replace 1-based line `line` of a file.
void set_line(const fs::path& p, int line, const std::string& text) {
  std::vector<std::string> v = lines_of(p);
  ASSERT_LE(line, static_cast<int>(v.size()));
  v[static_cast<std::size_t>(line - 1)] = text;
  std::ofstream f(p);
  for (const std::string& l : v) f << l << "\n";
}

DatasetOptions policy(BadInputPolicy p) {
  DatasetOptions o;
  o.policy = p;
  return o;
}

TEST(Dataset, WrittenNumbersReadBackExactlyAndReplaySamplesAreTheWritersOnes) {
  const fs::path dir = fresh("roundtrip");
  const Written w = write_small(dir);
  const Dataset d = load_dataset(dir.string());
  EXPECT_TRUE(d.skipped.empty());
  EXPECT_FALSE(d.stop_at);
  ASSERT_TRUE(d.initial);
  EXPECT_EQ(d.initial->t_ns, kT0);
  EXPECT_EQ(d.initial->x.wing.C_b_e, w.initial.wing.C_b_e);
  EXPECT_EQ(d.initial->x.wing.p_eb_e, w.initial.wing.p_eb_e);
  EXPECT_EQ(d.initial->x.wing.v_eb_e, w.initial.wing.v_eb_e);
  EXPECT_EQ(d.initial->x.gyro_bias_b, w.initial.gyro_bias_b);
  EXPECT_EQ(d.initial->x.accel_bias_b, w.initial.accel_bias_b);
  EXPECT_EQ(d.initial->x.lead.p_L_e, w.initial.lead.p_L_e);
  EXPECT_EQ(d.initial->x.lead.v_L_L, w.initial.lead.v_L_L);
  EXPECT_EQ(d.initial->x.lead.rpy_rad, w.initial.lead.rpy_rad);
  EXPECT_EQ(d.initial->x.wing.t_s, w.initial.wing.t_s);
  ASSERT_TRUE(d.initial->P0);
  EXPECT_EQ(*d.initial->P0, w.P0);

  // The samples the replay rebuilds are bit for bit those write_imu returned.
  ASSERT_EQ(d.imu_records.size(), static_cast<std::size_t>(kImu));
  std::int64_t prev = d.initial->t_ns;
  for (int k = 0; k < kImu; ++k) {
    const ins::ImuSample s = imu_sample_of(d.imu_records[static_cast<std::size_t>(k)], prev);
    prev = d.imu_records[static_cast<std::size_t>(k)].t_ns;
    const ins::ImuSample& e = w.samples[static_cast<std::size_t>(k)];
    EXPECT_EQ(s.t_s, e.t_s);
    EXPECT_EQ(s.dt_s, e.dt_s);
    EXPECT_EQ(s.dtheta_ib_b, e.dtheta_ib_b) << k;
    EXPECT_EQ(s.dv_ib_b, e.dv_ib_b) << k;
  }
  // And they are the input to rounding: the interval is 10 ms to the ns, the increments the
  // input's to a few ulps (rate = increment / dt, times the ns-quantised dt again).
  EXPECT_NEAR(w.samples[0].dt_s, 0.01, 1e-12);

  EXPECT_EQ(d.imu.rate_hz, 100.0);
  EXPECT_EQ(d.imu.preset, "hg1700");
  EXPECT_EQ(d.imu.gyroscope_noise_density, 8.7e-5);
  ASSERT_TRUE(d.camera);
  const CameraSensorInfo c = small_camera();
  EXPECT_EQ(d.camera->intrinsics.fx, c.intrinsics.fx);
  EXPECT_EQ(d.camera->intrinsics.cy, c.intrinsics.cy);
  EXPECT_EQ(d.camera->intrinsics.width, 32);
  EXPECT_EQ(d.camera->intrinsics.height, 24);
  EXPECT_EQ(d.camera->mount.C_W_c, c.mount.C_W_c);
  EXPECT_EQ(d.camera->mount.p_c_W_m, c.mount.p_c_W_m);
  ASSERT_EQ(d.images.size(), static_cast<std::size_t>(kImages));
  DataIssue issue;
  const cv::Mat f = read_image(d.images[1], "cam0/data.csv", cv::Size(32, 24), &issue);
  ASSERT_FALSE(f.empty()) << issue.text();
  EXPECT_EQ(f.type(), CV_8UC1);
  EXPECT_EQ(f.at<unsigned char>(3, 4), 20);  // frame k = 20 was filled with 20

  ASSERT_EQ(d.truth.size(), 5u);
  EXPECT_EQ(d.truth[0].wing.nav.p_eb_e, w.initial.wing.p_eb_e + geo::Vec3::Constant(10.0));
  EXPECT_EQ(d.truth[0].wing.gyro_bias_rad_per_s, geo::Vec3(1e-6, 2e-6, 3e-6));
  // The attitude goes through a quaternion: exact to rounding (1e-15 per element).
  EXPECT_LT((d.truth[0].wing.nav.C_b_e - w.initial.wing.C_b_e).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Dataset, TumLinesHoldExactSecondsAndTheHamiltonQuaternion) {
  // 90 deg about z: q = (cos 45, 0, 0, sin 45), written x y z w.
  const Eigen::Matrix3d Cz = geo::exp_so3(geo::Vec3(0.0, 0.0, 1.5707963267948966));
  const std::string l = tum_line(1'500'000'001, Eigen::Vector3d(1.0, -2.5, 30.0), Cz);
  EXPECT_EQ(l.substr(0, 27), "1.500000001 1 -2.5 30 0 0 0");
  std::istringstream in(l);
  double t, x, y, z, qx, qy, qz, qw;
  in >> t >> x >> y >> z >> qx >> qy >> qz >> qw;
  EXPECT_NEAR(qz, std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(qw, std::sqrt(0.5), 1e-15);
  EXPECT_EQ(tum_line(-1, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity()).substr(0, 12),
            "-0.000000001");
}

TEST(DatasetBadInput, MissingImuFileOrFolderIsAnErrorNamingIt) {
  const fs::path dir = fresh("missing_imu");
  write_small(dir);
  fs::remove(dir / "imu0/data.csv");
  try {
    load_dataset(dir.string(), policy(BadInputPolicy::kSkip));
    FAIL() << "no error";
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find("imu0/data.csv"), std::string::npos) << e.what();
    EXPECT_EQ(e.issue().kind, "missing_file");
  }
  try {
    load_dataset((dir / "nonexistent").string());
    FAIL() << "no error";
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find("no such dataset folder"), std::string::npos) << e.what();
  }
  const fs::path dir2 = fresh("missing_cam_data");
  write_small(dir2);
  fs::remove_all(dir2 / "cam0/data");
  EXPECT_THROW(load_dataset(dir2.string(), policy(BadInputPolicy::kSkip)), DatasetError);
  // Without an initial state and without truth the filter cannot start.
  const fs::path dir3 = fresh("no_initial");
  write_small(dir3);
  fs::remove(dir3 / "initial_state.yaml");
  EXPECT_NO_THROW(load_dataset(dir3.string()));  // starts from the truth
  fs::remove_all(dir3 / "leader_groundtruth0");
  EXPECT_THROW(load_dataset(dir3.string()), DatasetError);  // half the truth is missing
  fs::remove_all(dir3 / "state_groundtruth_estimate0");
  EXPECT_THROW(load_dataset(dir3.string()), DatasetError);
}

TEST(DatasetBadInput, ListedImageThatDoesNotExist) {
  const fs::path dir = fresh("missing_image");
  write_small(dir);
  fs::remove(dir / "cam0/data" /
             (std::to_string(kT0 + 300'000'000) + ".png"));  // 3rd frame, line 4
  const Dataset f = load_dataset(dir.string(), policy(BadInputPolicy::kFail));
  ASSERT_TRUE(f.stop_at);
  EXPECT_EQ(f.stop_at->kind, "missing_file");
  EXPECT_EQ(f.stop_at->line, 4);
  EXPECT_NE(f.stop_at->text().find("cam0/data.csv:4:"), std::string::npos) << f.stop_at->text();
  // The data stop before it: two frames, and the IMU up to the last good frame's time.
  EXPECT_EQ(f.images.size(), 2u);
  EXPECT_EQ(f.imu_records.back().t_ns, kT0 + 200'000'000);
  const Dataset s = load_dataset(dir.string(), policy(BadInputPolicy::kSkip));
  EXPECT_FALSE(s.stop_at);
  ASSERT_EQ(s.skipped.size(), 1u);
  EXPECT_EQ(s.skipped[0].line, 4);
  EXPECT_EQ(s.images.size(), 3u);
  EXPECT_EQ(s.imu_records.size(), static_cast<std::size_t>(kImu));
}

// One corrupted IMU line (sample 21, file line 22): fail keeps the 20 before it, skip drops it.
void expect_imu_issue(const std::string& name, const std::string& text, const std::string& kind,
                      int kept_on_skip = kImu - 1) {
  const fs::path dir = fresh(name);
  write_small(dir, false);
  set_line(dir / "imu0/data.csv", 22, text);
  const Dataset f = load_dataset(dir.string(), policy(BadInputPolicy::kFail));
  ASSERT_TRUE(f.stop_at) << name;
  EXPECT_EQ(f.stop_at->kind, kind);
  EXPECT_EQ(f.stop_at->line, 22);
  EXPECT_NE(f.stop_at->text().find("imu0/data.csv:22: "), std::string::npos) << f.stop_at->text();
  EXPECT_EQ(f.imu_records.size(), 20u);
  EXPECT_EQ(f.truth.size(),
            2u);  // the truth at samples 10 and 20; those after the stop are dropped
  const Dataset s = load_dataset(dir.string(), policy(BadInputPolicy::kSkip));
  EXPECT_FALSE(s.stop_at);
  // The dropped record leaves a 20 ms step behind it, itself a gap (> 15 ms), also counted.
  ASSERT_EQ(s.skipped.size(), 2u) << name;
  EXPECT_EQ(s.skipped[0].kind, kind);
  EXPECT_EQ(s.skipped[0].line, 22);
  EXPECT_EQ(s.skipped[1].kind, "gap");
  EXPECT_EQ(s.skipped[1].line, 23);
  EXPECT_EQ(s.imu_records.size(), static_cast<std::size_t>(kept_on_skip));
}

std::string imu_line(std::int64_t t_ns, const std::string& gx = "0.01") {
  return std::to_string(t_ns) + "," + gx + ",0,0,0,0,-9.8";
}

TEST(DatasetBadInput, MalformedCsvLines) {
  expect_imu_issue("malformed_fields", std::to_string(kT0 + 200'000'000) + ",1,2,3", "malformed");
  expect_imu_issue("malformed_number", imu_line(kT0 + 200'000'000, "0.0x1"), "malformed");
  expect_imu_issue("malformed_time", imu_line(0).replace(0, 1, "t"), "malformed");
}

TEST(DatasetBadInput, NanAndInfValues) {
  expect_imu_issue("nan", imu_line(kT0 + 200'000'000, "nan"), "non_finite");
  expect_imu_issue("inf", imu_line(kT0 + 200'000'000, "-inf"), "non_finite");
}

TEST(DatasetBadInput, NonMonotonicTimestamps) {
  expect_imu_issue("non_monotonic", imu_line(kT0 + 150'000'000), "non_monotonic");
}

TEST(DatasetBadInput, DuplicateTimestamps) {
  expect_imu_issue("duplicate", imu_line(kT0 + 200'000'000), "duplicate");
}

TEST(DatasetBadInput, GapsInTheImuStream) {
  // Samples 22..24 removed: a 40 ms step where 15 ms is the limit (1.5 intervals).
  const fs::path dir = fresh("gap");
  write_small(dir, false);
  std::vector<std::string> v = lines_of(dir / "imu0/data.csv");
  v.erase(v.begin() + 22, v.begin() + 25);  // file lines 23..25
  {
    std::ofstream f(dir / "imu0/data.csv");
    for (const std::string& l : v) f << l << "\n";
  }
  const Dataset f = load_dataset(dir.string(), policy(BadInputPolicy::kFail));
  ASSERT_TRUE(f.stop_at);
  EXPECT_EQ(f.stop_at->kind, "gap");
  EXPECT_EQ(f.stop_at->line, 23);
  EXPECT_NE(f.stop_at->message.find("gap of 40.000 ms"), std::string::npos) << f.stop_at->message;
  EXPECT_EQ(f.imu_records.size(), 21u);
  // Skip: the gap is counted, the sample after it kept (the filter propagates across).
  const Dataset s = load_dataset(dir.string(), policy(BadInputPolicy::kSkip));
  ASSERT_EQ(s.skipped.size(), 1u);
  EXPECT_EQ(s.skipped[0].kind, "gap");
  EXPECT_EQ(s.imu_records.size(), static_cast<std::size_t>(kImu - 3));
}

TEST(DatasetBadInput, UnreadableAndWrongSizeImages) {
  const fs::path dir = fresh("bad_images");
  write_small(dir);
  const Dataset d = load_dataset(dir.string());
  ASSERT_EQ(d.images.size(), static_cast<std::size_t>(kImages));
  std::ofstream(d.images[0].path, std::ios::trunc) << "this is not a PNG";
  cv::imwrite(d.images[1].path, cv::Mat(24, 30, CV_8UC1, cv::Scalar(1)));
  cv::imwrite(d.images[2].path, cv::Mat(24, 32, CV_8UC3, cv::Scalar(1, 2, 3)));
  cv::imwrite(d.images[3].path, cv::Mat(24, 32, CV_16UC1, cv::Scalar(65535)));
  const std::string csv = (dir / "cam0/data.csv").string();
  DataIssue i;
  EXPECT_TRUE(read_image(d.images[0], csv, cv::Size(32, 24), &i).empty());
  EXPECT_EQ(i.kind, "bad_image");
  EXPECT_NE(i.text().find("cam0/data.csv:2: "), std::string::npos) << i.text();
  EXPECT_NE(i.text().find("cannot be decoded"), std::string::npos) << i.text();
  EXPECT_TRUE(read_image(d.images[1], csv, cv::Size(32, 24), &i).empty());
  EXPECT_NE(i.text().find("cam0/data.csv:3: "), std::string::npos) << i.text();
  EXPECT_NE(i.text().find("is 30x24, cam0/sensor.yaml says 32x24"), std::string::npos) << i.text();
  EXPECT_TRUE(read_image(d.images[2], csv, cv::Size(32, 24), &i).empty());
  EXPECT_NE(i.message.find("single-channel"), std::string::npos) << i.text();
  // 16-bit is accepted, on the 8-bit scale.
  const cv::Mat m = read_image(d.images[3], csv, cv::Size(32, 24), &i);
  ASSERT_FALSE(m.empty());
  EXPECT_FLOAT_EQ(m.at<float>(0, 0), 255.0f);
}

TEST(DatasetBadInput, BadSensorYamlNamesFileLineAndKey) {
  const fs::path dir = fresh("bad_yaml");
  write_small(dir);
  const std::vector<std::string> original = lines_of(dir / "cam0/sensor.yaml");
  // Rewrites one key's line of cam0/sensor.yaml; returns its line number.
  const auto set = [&](const std::string& key, const std::string& line_text) {
    std::vector<std::string> v = original;
    int line = 0;
    for (std::size_t k = 0; k < v.size(); ++k) {
      if (v[k].rfind(key, 0) == 0) {
        v[k] = line_text;
        line = static_cast<int>(k) + 1;
      }
    }
    std::ofstream f(dir / "cam0/sensor.yaml");
    for (const std::string& l : v) f << l << "\n";
    return line;
  };
  // A lens the replay undistorts: radial-tangential coefficients are read as written.
  set("distortion_coefficients", "distortion_coefficients: [-0.05, 0.01, 0.001, -0.002]");
  const Dataset ok = load_dataset(dir.string());
  ASSERT_TRUE(ok.camera);
  EXPECT_EQ(ok.camera->intrinsics.distortion, render::DistortionModel::kRadTan);
  EXPECT_EQ(ok.camera->intrinsics.distortion_coefficients[0], -0.05);
  EXPECT_EQ(ok.camera->intrinsics.distortion_coefficients[3], -0.002);
  // An unknown model, and coefficients without a model: file, line and key.
  for (const auto& [key, text] :
       {std::pair<std::string, std::string>{"distortion_model", "distortion_model: barrel"},
        {"distortion_model", "distortion_model: none"}}) {
    const int line = set(key, text);
    if (text.find("none") != std::string::npos) {
      // "none" with the non-zero coefficients written above
      std::vector<std::string> v = lines_of(dir / "cam0/sensor.yaml");
      for (std::string& l : v) {
        if (l.rfind("distortion_coefficients", 0) == 0)
          l = "distortion_coefficients: [0.1, 0, 0, 0]";
      }
      std::ofstream f(dir / "cam0/sensor.yaml");
      for (const std::string& l : v) f << l << "\n";
    }
    try {
      load_dataset(dir.string());
      FAIL() << "no error for " << text;
    } catch (const DatasetError& e) {
      const bool none = text.find("none") != std::string::npos;
      const std::string want =
          "cam0/sensor.yaml:" + (none ? std::string("") : std::to_string(line) + ": ") +
          (none ? "" : key);
      EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
      if (none) {
        EXPECT_NE(std::string(e.what()).find("distortion_coefficients"), std::string::npos);
      }
    }
  }
  // Issue 21 N11: a resolution the renderer cannot draw is refused when read, located.
  const int line = set("resolution", "resolution: [1000000, 24]");
  try {
    load_dataset(dir.string());
    FAIL() << "no error for a 1000000 px wide camera";
  } catch (const DatasetError& e) {
    EXPECT_NE(std::string(e.what()).find("cam0/sensor.yaml:" + std::to_string(line) +
                                         ": resolution: each side at most 16384 px"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace prenav::io
