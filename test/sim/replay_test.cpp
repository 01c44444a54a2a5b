// Replay of a dataset (issue 7). A small simulated run (truth, IMU simulator, rendered frames,
// image update, EKF: the loop of monte_carlo.cpp) writes itself as a dataset through
// io::DatasetWriter, feeding its estimator the very samples and 8-bit frames it writes; the
// replay of that dataset reproduces its estimates; the real-time replay with an artificial
// image-processing delay (delayed measurements, re-propagation) ends within the filter's
// 1-sigma of it; bad data under both policies.
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/filter/ekf.hpp>
#include <prenav/filter/health.hpp>
#include <prenav/ins/imu_simulator.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/render/model.hpp>
#include <prenav/sim/replay.hpp>
#include <prenav/sim/scenario.hpp>
#include <prenav/update/pose_renderer.hpp>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <unistd.h>
#include <vector>

namespace prenav::sim {
namespace {

namespace fs = std::filesystem;

constexpr double kSimDuration_s = 3.0;  // 768 IMU samples (H764-G, 256 Hz), 3 frames at 1 Hz

// One folder per process: ctest runs each test of a suite in its own process, in parallel,
// and every process's SetUpTestSuite() writes its own dataset.
fs::path out_dir(const std::string& name) {
  const fs::path d = fs::path(PRENAV_BINARY_DIR) / "test_output" / "replay" /
                     (name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

Scenario scenario() {
  return read_scenario(std::string(PRENAV_SOURCE_DIR) + "/config/scenarios/precontact_nav.yaml",
                       {std::string(PRENAV_SOURCE_DIR) + "/config"});
}

io::BodyState body(const dynamics::BodyTruth& b) {
  io::BodyState s;
  s.nav = b.nav_state();
  return s;
}

// The in-memory simulated run and the dataset it wrote.
struct SimRun {
  std::vector<filter::RelativeNavSolution> est;  // at t0 and each 1 Hz epoch
  std::vector<double> nis;
  std::vector<std::string> status;
  fs::path dataset;
  Scenario s;
};

SimRun simulate(const fs::path& dir) {
  SimRun out;
  out.s = scenario();
  const Scenario& s = out.s;
  const ImageSensorConfig& ic = s.image;
  auto lead = std::make_shared<dynamics::LevelFlight>(s.trajectory);
  const dynamics::Formation wing(lead, s.formation.geometry, s.formation.schedule);
  const double dt = s.filter.imu.sample_interval_s;
  const double t0 = s.trajectory.t0_s;
  const int steps = static_cast<int>(std::lround(kSimDuration_s / dt));
  const int per_frame = static_cast<int>(std::lround(1.0 / (s.sensor_rate_hz * dt)));

  const render::Mesh mesh = render::load_model(ic.model_path);
  update::RendererPyramid pyramid(ic.renderer, mesh, ic.update.required_downscales());
  update::ImageUpdater updater(ic.update, pyramid.levels());
  render::RendererConfig tc = ic.renderer;
  tc.downscale = 1;
  tc.max_tiles = 1;
  render::BatchRenderer truth_renderer(tc, mesh);

  io::ImuSensorInfo imu_info;
  imu_info.rate_hz = 1.0 / dt;
  imu_info.preset = "h764g";
  imu_info.gyroscope_noise_density = s.filter.imu.gyro_arw_rad_per_sqrt_s;
  imu_info.accelerometer_noise_density = s.filter.imu.accel_vrw_m_per_s_per_sqrt_s;
  io::CameraSensorInfo cam{s.sensor_rate_hz, ic.renderer.camera, s.filter.camera};
  io::DatasetWriter w(dir.string(), imu_info, cam);

  const filter::Mat24 P0 = s.filter.initial_covariance();
  const filter::NominalState x0 = w.write_initial_state(
      filter::nominal_from(wing.at(t0).nav_state(), lead->at(t0).nav_state()), &P0);
  filter::RelativeNavFilter ekf(s.filter, x0, P0);
  filter::IntegrityMonitor monitor(s.filter.integrity);
  ins::ImuSimulator imu(s.filter.imu, 42);
  std::mt19937_64 rng(43);
  std::normal_distribution<double> normal(0.0, 1.0);

  const auto log = [&](int i, const std::string& status, double nis) {
    io::BodyState wb = body(wing.at(t0 + i * dt));
    wb.gyro_bias_rad_per_s = imu.gyro_bias_rad_per_s();
    wb.accel_bias_m_per_s2 = imu.accel_bias_m_per_s2();
    w.write_truth(ekf.nominal().wing.t_s, wb, body(lead->at(t0 + i * dt)));
    ekf.propagate_covariance();
    out.est.push_back(ekf.state());
    out.status.push_back(status);
    out.nis.push_back(nis);
  };
  log(0, "none", NAN);
  for (int i = 1; i <= steps; ++i) {
    ekf.propagate(w.write_imu(imu.corrupt(dynamics::ideal_imu(wing, t0 + i * dt, dt))));
    if (i % per_frame != 0) continue;
    const double t_s = ekf.nominal().wing.t_s;
    const filter::NominalState truth =
        filter::nominal_from(wing.at(t0 + i * dt).nav_state(), lead->at(t0 + i * dt).nav_state());
    geo::Vec6 jitter;
    for (int k = 0; k < 6; ++k) jitter(k) = ic.jitter.sigma(k) * normal(rng);
    const geo::RelativePose pose = filter::relative_pose(truth.wing, truth.lead, s.filter.camera);
    const cv::Mat frame = truth_renderer.render({pose.boxplus(jitter)}).tile(0).clone();
    w.write_image(t_s, frame);  // the estimator sees exactly the 8-bit frame written
    const geo::RelativePose predicted = ekf.predicted_measurement();
    const geo::Mat6 prior = ekf.measurement_covariance_prior() * monitor.prior_inflation();
    const update::UpdateResult r = updater.update(predicted, prior, frame, t_s);
    double nis = NAN;
    std::string status = update::status_name(r.status);
    if (r.ok()) {
      geo::RelativePoseMeasurement z = r.measurement;
      z.R.diagonal() += ic.jitter.sigma.cwiseAbs2();
      filter::UpdateResult u;
      if (monitor.update(ekf, z, &u) == filter::UpdateHealth::kAccepted) {
        nis = u.nis;
      } else {
        status = "gated";
      }
    } else {
      monitor.record(filter::UpdateHealth::kSearchFailed);
    }
    log(i, status, nis);
  }
  w.close();
  out.dataset = dir;
  return out;
}

ReplayConfig replay_config(const Scenario& s) {
  ReplayConfig c;
  c.filter = s.filter;
  c.model_path = s.image.model_path;
  c.renderer = s.image.renderer;
  c.update = s.image.update;
  c.extra_R_sigma = s.image.jitter.sigma;
  return c;
}

class Replay : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { sim_ = new SimRun(simulate(out_dir("sim_dataset"))); }
  static void TearDownTestSuite() {
    delete sim_;
    sim_ = nullptr;
  }
  static SimRun* sim_;
};
SimRun* Replay::sim_ = nullptr;

// |a - b| <= 1e-9 max(|a|, |b|), with a 1e-12 floor for components that are zero to rounding.
void expect_rel(double a, double b, const std::string& what) {
  EXPECT_LE(std::abs(a - b), 1e-9 * std::max(std::abs(a), std::abs(b)) + 1e-12)
      << what << ": " << a << " vs " << b;
}

void expect_same_estimate(const filter::RelativeNavSolution& a,
                          const filter::RelativeNavSolution& b, const std::string& where) {
  expect_rel(a.t_s, b.t_s, where + " t");
  for (int k = 0; k < 3; ++k) {
    expect_rel(a.p_LW_W_m(k), b.p_LW_W_m(k), where + " p_W");
    expect_rel(a.p_LW_n_m(k), b.p_LW_n_m(k), where + " p_n");
    for (int j = 0; j < 3; ++j) expect_rel(a.C_L_W(k, j), b.C_L_W(k, j), where + " C_L_W");
  }
  for (int k = 0; k < 6; ++k) expect_rel(a.cov_W(k, k), b.cov_W(k, k), where + " cov_W");
}

TEST_F(Replay, DatasetReplayReproducesTheSimulatedEstimates) {
  const io::Dataset d = io::load_dataset(sim_->dataset.string());
  ASSERT_EQ(d.images.size(), 3u);
  ASSERT_EQ(d.truth.size(), 4u);
  ReplayEngine engine(replay_config(sim_->s), d);
  const ReplayResult r = engine.run();
  ASSERT_EQ(r.run.samples.size(), sim_->est.size());
  int applied = 0;
  for (std::size_t k = 0; k < sim_->est.size(); ++k) {
    const std::string where = "row " + std::to_string(k);
    expect_same_estimate(r.estimates[k], sim_->est[k], where);
    EXPECT_EQ(r.run.samples[k].status, sim_->status[k]) << where;
    if (std::isfinite(sim_->nis[k])) {
      ++applied;
      expect_rel(r.run.samples[k].nis, sim_->nis[k], where + " nis");
    }
    EXPECT_TRUE(r.row_has_truth[k]);
    // The truth came back through the files: its error is scored.
    EXPECT_TRUE(std::isfinite(r.run.samples[k].nees)) << where;
  }
  EXPECT_EQ(applied, 3);  // every frame gave an applied update (else the test proves less)
  EXPECT_EQ(r.updates_applied, 3);
  EXPECT_EQ(r.latency_ms.size(), 3u);
}

TEST_F(Replay, RealTimeWithProcessingDelayEndsWithinOneSigmaOfTheNonDelayedReplay) {
  const io::Dataset d = io::load_dataset(sim_->dataset.string());
  ReplayConfig c = replay_config(sim_->s);
  const ReplayResult seq = ReplayEngine(c, d).run();
  c.realtime = true;
  c.speed = 2.0;           // 3 s of data in about 1.5 s of wall time
  c.image_delay_s = 0.15;  // wall: 0.3 s of sensor time, ~77 IMU samples to re-propagate
  std::vector<std::string> live_status;
  const ReplayResult rt = ReplayEngine(c, d).run(
      [&](const RunSample& s, std::int64_t, const filter::RelativeNavSolution&) {
        live_status.push_back(s.status);
      });
  // Every measurement went through the delayed path.
  EXPECT_EQ(rt.delayed_updates, 3);
  EXPECT_GT(rt.max_buffered_events, 0u);
  RecordProperty("overlapped", rt.overlapped);
  ASSERT_EQ(rt.latency_ms.size(), 3u);
  for (double ms : rt.latency_ms) EXPECT_TRUE(std::isfinite(ms));
  ASSERT_EQ(live_status.size(), seq.run.samples.size());
  for (std::size_t k = 1; k < live_status.size(); ++k) EXPECT_EQ(live_status[k], "pending");

  ASSERT_EQ(rt.run.samples.size(), seq.run.samples.size());
  ASSERT_EQ(rt.available.size(), seq.run.samples.size());
  for (std::size_t k = 0; k < seq.run.samples.size(); ++k) {
    const RunSample& a = rt.run.samples[k];
    const RunSample& b = seq.run.samples[k];
    const std::string where = "row " + std::to_string(k);
    EXPECT_EQ(a.status, b.status) << where;
    for (int i = 0; i < 3; ++i) {
      // Issue 7's criterion: within the filter's 1-sigma of the non-delayed estimate ...
      EXPECT_LE(std::abs(a.est_p_W_m(i) - b.est_p_W_m(i)), b.sigma_p_W_m(i)) << where;
      EXPECT_LE(std::abs(a.est_rpy_deg(i) - b.est_rpy_deg(i)), b.sigma_att_W_deg(i)) << where;
      // ... and the live estimate, logged before the measurement came in, differs from it by
      // the update's correction, which has covariance P_prior - P_post <= P_prior: inside 4
      // prior sigmas (the live row's sigma) but for a 6e-5 chance per component.
      const RunSample& live = rt.available[k];
      EXPECT_LE(std::abs(live.est_p_W_m(i) - b.est_p_W_m(i)), 4.0 * live.sigma_p_W_m(i)) << where;
    }
    // The re-propagation repeats the non-delayed replay's operations on the restored snapshot,
    // so the estimates agree to rounding (a stronger property than the criterion above).
    // - unless a frame was captured while the previous one was still being measured (a loaded
    // machine): its search then started from a prior without that measurement.
    if (rt.overlapped == 0) expect_same_estimate(rt.estimates[k], seq.estimates[k], where);
  }
}

// A stuck camera buffer in a recorded dataset: the third frame's file holds the first frame's
// bytes. The replay must refuse it before the search (repeated_frame, counted as a rejection),
// offline and in real time, and apply the other two.
TEST_F(Replay, RepeatedFrameInTheDatasetIsRefused) {
  const fs::path dir = out_dir("sim_dataset_stuck");
  fs::remove_all(dir);
  fs::copy(sim_->dataset, dir, fs::copy_options::recursive);
  const io::Dataset original = io::load_dataset(dir.string());
  ASSERT_EQ(original.images.size(), 3u);
  fs::copy_file(original.images[0].path, original.images[2].path,
                fs::copy_options::overwrite_existing);
  const io::Dataset d = io::load_dataset(dir.string());
  ReplayConfig c = replay_config(sim_->s);
  for (bool realtime : {false, true}) {
    c.realtime = realtime;
    c.speed = 2.0;
    c.image_delay_s = realtime ? 0.15 : 0.0;
    const ReplayResult r = ReplayEngine(c, d).run();
    int repeated = 0;
    for (const RunSample& x : r.run.samples) repeated += x.status == "repeated_frame";
    EXPECT_EQ(repeated, 1) << (realtime ? "real time" : "offline");
    EXPECT_EQ(r.updates_applied, 2) << (realtime ? "real time" : "offline");
  }
}

TEST(ReplayConfigFile, ReplayFileAndScenarioFileBothConfigureTheReplay) {
  const std::vector<std::string> dirs{std::string(PRENAV_SOURCE_DIR) + "/config"};
  const ReplayConfig r =
      read_replay_config(std::string(PRENAV_SOURCE_DIR) + "/config/replay.yaml", dirs);
  EXPECT_EQ(r.data.policy, io::BadInputPolicy::kFail);
  EXPECT_EQ(r.data.max_gap_intervals, 1.5);
  EXPECT_EQ(r.filter.imu.name, "H764-G");
  EXPECT_TRUE(fs::exists(r.model_path)) << r.model_path;
  EXPECT_EQ(r.update.search, update::SearchKind::kGaussNewton);
  const Scenario s = scenario();
  const ReplayConfig c = read_replay_config(s.source_file, dirs);
  EXPECT_EQ(c.name, "precontact_nav");
  EXPECT_EQ(c.model_path, s.image.model_path);
  EXPECT_EQ(c.extra_R_sigma, s.image.jitter.sigma);  // add_to_R: true
  // A typo is refused with file:line and the key path.
  const fs::path bad = out_dir("bad_config") / "replay.yaml";
  fs::create_directories(bad.parent_path());
  std::ofstream(bad) << "replay:\n  bad_input: sometimes\nfilter:\n  imu_preset: h764g\n";
  try {
    read_replay_config(bad.string(), dirs);
    FAIL() << "no error";
  } catch (const io::ConfigError& e) {
    EXPECT_EQ(e.line(), 2) << e.what();
    EXPECT_NE(std::string(e.what()).find("replay.bad_input"), std::string::npos) << e.what();
  }
}

// ---- bad data through the engine (a stand-in image update: fast, no renderer) --------------

// 2 s of level IMU data, 4 frames of 32x24 at 2 Hz, truth at the frames.
fs::path small_dataset(const std::string& name) {
  const fs::path dir = out_dir(name);
  const Scenario s = scenario();
  auto lead = std::make_shared<dynamics::LevelFlight>(s.trajectory);
  const dynamics::Formation wing(lead, s.formation.geometry, s.formation.schedule);
  io::ImuSensorInfo imu;
  imu.rate_hz = 100.0;
  io::CameraSensorInfo cam{2.0, render::CameraIntrinsics{40.0, 40.0, 15.5, 11.5, 32, 24},
                           s.filter.camera};
  io::DatasetWriter w(dir.string(), imu, cam);
  const double t0 = s.trajectory.t0_s;
  w.write_initial_state(filter::nominal_from(wing.at(t0).nav_state(), lead->at(t0).nav_state()));
  for (int i = 1; i <= 200; ++i) {
    const double t = t0 + i * 0.01;
    w.write_imu(dynamics::ideal_imu(wing, t, 0.01));
    if (i % 50 == 0) {
      w.write_image(t, cv::Mat(24, 32, CV_8UC1, cv::Scalar(i)));
      w.write_truth(t, body(wing.at(t)), body(lead->at(t)));
    }
  }
  return dir;
}

// A stand-in for the image update: a measurement of the predicted pose itself (innovation 0).
MeasureFactory echo_measure() {
  return [] {
    return [](const geo::RelativePose& p, const geo::Mat6&, const cv::Mat& frame, double t_s) {
      update::UpdateResult r;
      r.measurement.t_s = t_s;
      r.measurement.pose = p;
      r.measurement.R = geo::Mat6::Identity() * 1e-2;
      EXPECT_EQ(frame.size(), cv::Size(32, 24));
      return r;
    };
  };
}

ReplayConfig small_config(io::BadInputPolicy policy) {
  ReplayConfig c;
  c.filter = scenario().filter;
  c.data.policy = policy;
  return c;
}

TEST(ReplayBadInput, UnreadableAndWrongSizeImagesFailWithFileAndLineOrAreSkippedAndCounted) {
  const fs::path dir = small_dataset("bad_images");
  const io::Dataset d0 = io::load_dataset(dir.string());
  ASSERT_EQ(d0.images.size(), 4u);
  std::ofstream(d0.images[1].path, std::ios::trunc) << "garbage";           // csv line 3
  cv::imwrite(d0.images[2].path, cv::Mat(20, 32, CV_8UC1, cv::Scalar(3)));  // csv line 4

  {
    const io::Dataset d =
        io::load_dataset(dir.string(), small_config(io::BadInputPolicy::kFail).data);
    ReplayEngine e(small_config(io::BadInputPolicy::kFail), d, echo_measure());
    try {
      e.run();
      FAIL() << "no error";
    } catch (const io::DatasetError& err) {
      EXPECT_NE(std::string(err.what()).find("cam0/data.csv:3: "), std::string::npos) << err.what();
      EXPECT_EQ(err.issue().kind, "bad_image");
    }
    // What came before is kept: the first frame's epoch.
    ASSERT_EQ(e.partial().run.samples.size(), 1u);
    EXPECT_EQ(e.partial().run.samples[0].status, "ok");
  }
  {
    const io::Dataset d =
        io::load_dataset(dir.string(), small_config(io::BadInputPolicy::kSkip).data);
    ReplayEngine e(small_config(io::BadInputPolicy::kSkip), d, echo_measure());
    const ReplayResult r = e.run();
    ASSERT_EQ(r.run.samples.size(), 4u);
    EXPECT_EQ(r.run.samples[0].status, "ok");
    EXPECT_EQ(r.run.samples[1].status, "bad_image");
    EXPECT_EQ(r.run.samples[2].status, "bad_image");
    EXPECT_EQ(r.run.samples[3].status, "ok");
    ASSERT_EQ(r.skipped.size(), 2u);
    EXPECT_EQ(r.skipped[0].line, 3);
    EXPECT_EQ(r.skipped[1].line, 4);
    EXPECT_NE(r.skipped[1].message.find("is 32x20"), std::string::npos) << r.skipped[1].message;
    EXPECT_EQ(r.updates_applied, 2);
  }
}

TEST(ReplayBadInput, BadImuRecordUnderFailReplaysUpToItThenReportsIt) {
  const fs::path dir = small_dataset("bad_imu");
  // Sample 120 (file line 121) becomes NaN: the data stop after t = 1.19 s.
  std::vector<std::string> lines;
  {
    std::ifstream f(dir / "imu0/data.csv");
    for (std::string l; std::getline(f, l);) lines.push_back(l);
  }
  lines[120] = lines[120].substr(0, lines[120].find(',')) + ",nan,0,0,0,0,-9.8";
  {
    std::ofstream f(dir / "imu0/data.csv");
    for (const std::string& l : lines) f << l << "\n";
  }
  const ReplayConfig c = small_config(io::BadInputPolicy::kFail);
  const io::Dataset d = io::load_dataset(dir.string(), c.data);
  ReplayEngine e(c, d, echo_measure());
  try {
    e.run();
    FAIL() << "no error";
  } catch (const io::DatasetError& err) {
    EXPECT_NE(std::string(err.what()).find("imu0/data.csv:121: "), std::string::npos) << err.what();
  }
  // The frames at 0.5 s and 1.0 s were replayed.
  EXPECT_EQ(e.partial().run.samples.size(), 2u);
  // Skip: the NaN sample is dropped (the next interval spans 20 ms) and counted.
  ReplayConfig cs = small_config(io::BadInputPolicy::kSkip);
  const io::Dataset ds = io::load_dataset(dir.string(), cs.data);
  const ReplayResult r = ReplayEngine(cs, ds, echo_measure()).run();
  EXPECT_EQ(r.run.samples.size(), 4u);
  // The dropped sample leaves a 20 ms step, itself a gap (> 15 ms): two issues, lines 121, 122.
  ASSERT_EQ(r.skipped.size(), 2u);
  EXPECT_EQ(r.skipped[0].kind, "non_finite");
  EXPECT_EQ(r.skipped[1].kind, "gap");
  // Ideal IMU and zero-innovation updates: the estimate stays at the truth (the only errors are
  // the mechanization's and the 10 ms of rate held across the dropped sample, << 1 cm).
  for (const RunSample& s : r.run.samples) {
    EXPECT_LT(s.err_p_W_m.norm(), 0.01) << s.t_s;
  }
}

}  // namespace
}  // namespace prenav::sim
