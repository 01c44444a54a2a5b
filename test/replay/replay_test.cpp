// Replay of a dataset (issue 7) through the navigator. The simulator records one run of the
// default scenario as a dataset (sim::MonteCarlo::run with an io::DatasetWriter: the production
// pipeline, feeding its navigator the very samples and 8-bit frames it writes); the replay of
// that dataset reproduces the run's estimates exactly; the real-time replay (worker thread,
// delayed measurements, re-propagation), with an injected processing delay that makes frames
// overlap deterministically, ends with the same estimates under the queue_one policy and
// reports the frames a drop policy refuses; bad data under both policies.
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/io/dataset_writer.hpp>
#include <prenav/replay/replay.hpp>
#include <prenav/sim/monte_carlo.hpp>
#include <prenav/sim/scenario.hpp>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>
#include <vector>

namespace prenav::replay {
namespace {

namespace fs = std::filesystem;
using eval::RunResult;
using eval::RunSample;
using nav::FrameOutcome;
using sim::Scenario;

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
  Scenario s =
      sim::read_scenario(std::string(PRENAV_SOURCE_DIR) + "/config/scenarios/precontact_nav.yaml",
                         {std::string(PRENAV_SOURCE_DIR) + "/config"});
  s.duration_s = kSimDuration_s;
  return s;
}

io::BodyState body(const dynamics::BodyTruth& b) {
  io::BodyState s;
  s.nav = b.nav_state();
  return s;
}

// Run 0 of the scenario, recorded by the simulator as a dataset.
struct SimRun {
  RunResult run;
  fs::path dataset;
  Scenario s;
};

SimRun simulate(const fs::path& dir) {
  SimRun out;
  out.s = scenario();
  const sim::MonteCarlo mc(out.s);
  io::DatasetWriter w(dir.string(), sim::imu_sensor_info(out.s), sim::camera_sensor_info(out.s));
  out.run = mc.run(0, w);
  w.close();
  out.dataset = dir;
  return out;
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

// |a - b| <= 1e-9 max(|a|, |b|), with a 1e-12 floor for components that are zero to rounding:
// for quantities computed from the truth, which comes back from "%.17g" files through another
// conversion (the lead's Euler angles) than the simulator's.
void expect_rel(double a, double b, const std::string& what) {
  EXPECT_LE(std::abs(a - b), 1e-9 * std::max(std::abs(a), std::abs(b)) + 1e-12)
      << what << ": " << a << " vs " << b;
}

// The estimate columns of two rows, bit for bit (the same arithmetic on the same inputs).
void expect_same_estimate(const RunSample& a, const RunSample& b, const std::string& where) {
  EXPECT_EQ(a.t_s, b.t_s) << where;
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(a.est_p_W_m(k), b.est_p_W_m(k)) << where << " est_p axis " << k;
    EXPECT_EQ(a.est_rpy_deg(k), b.est_rpy_deg(k)) << where << " est_rpy axis " << k;
    EXPECT_EQ(a.sigma_p_W_m(k), b.sigma_p_W_m(k)) << where << " sigma_p axis " << k;
    EXPECT_EQ(a.sigma_att_W_deg(k), b.sigma_att_W_deg(k)) << where << " sigma_att axis " << k;
  }
  EXPECT_EQ(a.status, b.status) << where;
  EXPECT_EQ(std::isnan(a.nis), std::isnan(b.nis)) << where;
  if (!std::isnan(a.nis)) {
    EXPECT_EQ(a.nis, b.nis) << where;
  }
}

ReplayConfig replay_config(const Scenario& s) { return sim::replay_config_of(s); }

TEST_F(Replay, DatasetReplayReproducesTheSimulatedEstimates) {
  const io::Dataset d = io::load_dataset(sim_->dataset.string());
  ASSERT_EQ(d.images.size(), 3u);
  ASSERT_EQ(d.truth.size(), 4u);
  ReplayEngine engine(replay_config(sim_->s), d);
  const ReplayResult r = engine.run();
  const std::vector<RunSample>& sim = sim_->run.samples;
  ASSERT_EQ(r.run.samples.size(), sim.size());
  int applied = 0;
  for (std::size_t k = 0; k < sim.size(); ++k) {
    const std::string where = "row " + std::to_string(k);
    const RunSample& x = r.run.samples[k];
    expect_same_estimate(x, sim[k], where);
    applied += x.status == FrameOutcome::kAccepted;
    EXPECT_TRUE(r.row_has_truth[k]);
    // The truth came back through the files: its error is scored, as the simulator scored it.
    for (int a = 0; a < 3; ++a) expect_rel(x.err_p_W_m(a), sim[k].err_p_W_m(a), where + " err");
    expect_rel(x.nees, sim[k].nees, where + " nees");
  }
  EXPECT_EQ(applied, 3);  // every frame gave an applied update (else the test proves less)
  EXPECT_EQ(r.updates_applied, 3);
  EXPECT_EQ(r.latency_ms.size(), 3u);
}

// The real-time replay at half sensor speed with an injected processing delay of 2.8 s of
// wall time per frame: the 1 Hz frames arrive 2 s apart, so every frame after the first is
// captured while the previous one is measured. Deterministic: the delay, not the machine's
// load, makes them overlap - as long as an update itself takes under 1.2 s (the slack the
// schedule below leaves; it took 0.3-0.5 s under the sanitizers with the suite beside it,
// which broke the earlier 4x faster schedule's 0.3 s).
constexpr double kSpeed = 0.5;
constexpr double kImageDelay_s = 2.8;
ReplayResult realtime(const io::Dataset& d, nav::FramePolicy policy,
                      std::vector<RunSample>* live = nullptr) {
  ReplayConfig c = replay_config(scenario());
  c.realtime = true;
  c.speed = kSpeed;
  c.image_delay_s = kImageDelay_s;
  c.navigator.frame_policy = policy;
  return ReplayEngine(c, d).run([&](const RunSample& s, std::int64_t, const nav::Solution&) {
    if (live != nullptr) live->push_back(s);
  });
}

TEST_F(Replay, RealTimeWithOverlappingFramesQueuedEndsWithTheOfflineEstimates) {
  const io::Dataset d = io::load_dataset(sim_->dataset.string());
  const ReplayResult seq = ReplayEngine(replay_config(sim_->s), d).run();
  std::vector<RunSample> live;
  const ReplayResult rt = realtime(d, nav::FramePolicy::kQueueOne, &live);
  // Frames 2 and 3 waited for the worker (the injected delay), and every result was applied
  // after its capture time by re-propagation.
  EXPECT_EQ(rt.waited, 2);
  EXPECT_EQ(rt.dropped_busy, 0);
  EXPECT_EQ(rt.delayed_updates, 3);
  EXPECT_GT(rt.max_repropagated_samples, 0u);
  ASSERT_EQ(rt.latency_ms.size(), 3u);
  // Frame 3, fed 6 s of wall time in, waits for frame 2, which cannot start before frame 1
  // ends (2 + 2.8 s): it is done no earlier than 4.8 + 2.8 + 2.8 = 10.4 s, 4.4 s after it came.
  EXPECT_GE(rt.latency_ms.back(), 4400.0);
  ASSERT_EQ(live.size(), seq.run.samples.size());
  for (std::size_t k = 1; k < live.size(); ++k) {
    EXPECT_EQ(live[k].status, FrameOutcome::kPending) << "row " << k;
  }
  ASSERT_EQ(rt.run.samples.size(), seq.run.samples.size());
  ASSERT_EQ(rt.available.size(), seq.run.samples.size());
  for (std::size_t k = 0; k < seq.run.samples.size(); ++k) {
    const std::string where = "row " + std::to_string(k);
    // A queued frame's search starts from the prior with every earlier result in - the
    // offline replay's - and the re-propagation repeats the offline replay's operations: the
    // revised rows are the offline rows, bit for bit.
    expect_same_estimate(rt.run.samples[k], seq.run.samples[k], where);
    // The live row, logged before its measurement came in, differs from it by the update's
    // correction, whose covariance P_prior - P_post <= P_prior: inside 4 prior sigmas (the
    // live row's sigma) but for a 6e-5 chance per component.
    for (int i = 0; i < 3; ++i) {
      const RunSample& l = rt.available[k];
      EXPECT_LE(std::abs(l.est_p_W_m(i) - seq.run.samples[k].est_p_W_m(i)), 4.0 * l.sigma_p_W_m(i))
          << where;
    }
  }
}

TEST_F(Replay, RealTimeWithOverlappingFramesDroppingTheNewestReportsThem) {
  const io::Dataset d = io::load_dataset(sim_->dataset.string());
  const ReplayResult rt = realtime(d, nav::FramePolicy::kDropNewest);
  // Frame 2 arrives 2 s into frame 1's 2.8 s: dropped; frame 3 arrives 1.2 s after frame 1
  // is done: measured.
  EXPECT_EQ(rt.dropped_busy, 1);
  int dropped = 0, accepted = 0;
  for (const RunSample& x : rt.run.samples) {
    dropped += x.status == FrameOutcome::kDroppedBusy;
    accepted += x.status == FrameOutcome::kAccepted;
  }
  EXPECT_EQ(dropped, 1);
  EXPECT_EQ(accepted, 2);
  EXPECT_EQ(rt.updates_applied, 2);
}

// Replay against simulation where frames fail: a run of the glare fault scenario with blank
// frames added (from 2 s each frame blanked with probability 0.3, else given a glare blob with
// probability 0.3), 14 s, recorded and replayed. The refused frames (a blank one as no target,
// the identical blanks after it as repeated frames, glare the search fails on), the gated ones
// (the occlusion check refusing a converged result), the accepted ones between them and those
// after a run of refusals must come back with the simulator's statuses and, as above, its
// estimates bit for bit.
TEST(ReplayFaults, RefusedAndReacquiredFramesReproduceTheSimulatedRun) {
  Scenario s = sim::read_scenario(std::string(PRENAV_SOURCE_DIR) + "/config/faults_glare.yaml",
                                  {std::string(PRENAV_SOURCE_DIR) + "/config"});
  s.duration_s = 14.0;
  s.faults.start_s = 2.0;
  s.faults.blank_probability = 0.3;
  s.faults.occlusion_probability = 0.3;
  const fs::path dir = out_dir("faults_dataset");
  const sim::MonteCarlo mc(s);
  io::DatasetWriter w(dir.string(), sim::imu_sensor_info(s), sim::camera_sensor_info(s));
  const RunResult simulated = mc.run(0, w);
  w.close();
  int refused = 0, gated = 0, accepted_after_refusal = 0;
  bool after_refusal = false;
  for (const RunSample& x : simulated.samples) {
    if (x.status == FrameOutcome::kOccluded) ++gated;
    if (x.status != FrameOutcome::kNone && x.status != FrameOutcome::kAccepted) {
      ++refused;
      after_refusal = true;
    } else if (x.status == FrameOutcome::kAccepted && after_refusal) {
      ++accepted_after_refusal;
    }
  }
  ASSERT_GE(refused, 2) << "the seed must corrupt some frames";
  ASSERT_GE(gated, 1) << "the occlusion check must gate one";
  ASSERT_GE(accepted_after_refusal, 1) << "and a clean frame must follow a refusal";
  const ReplayResult replayed =
      ReplayEngine(replay_config(s), io::load_dataset(dir.string())).run();
  ASSERT_EQ(replayed.run.samples.size(), simulated.samples.size());
  for (std::size_t k = 0; k < simulated.samples.size(); ++k) {
    expect_same_estimate(replayed.run.samples[k], simulated.samples[k], "row " + std::to_string(k));
  }
}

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
    for (const RunSample& x : r.run.samples) repeated += x.status == FrameOutcome::kRepeatedFrame;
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
  EXPECT_EQ(r.navigator.filter.imu.name, "H764-G");
  EXPECT_TRUE(fs::exists(r.navigator.image.model_path)) << r.navigator.image.model_path;
  EXPECT_EQ(r.navigator.image.update.search, update::SearchKind::kGaussNewton);
  const Scenario s = scenario();
  const ReplayConfig c = sim::replay_config_of(s);
  EXPECT_EQ(c.name, "precontact_nav");
  EXPECT_EQ(c.navigator.image.model_path, s.image.model_path);
  EXPECT_EQ(c.navigator.image.extra_R_sigma, s.image.jitter.sigma);  // add_to_R: true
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
class EchoMeasurer final : public nav::FrameMeasurer {
 public:
  update::UpdateResult measure(const geo::RelativePose& p, const geo::Mat6&, const cv::Mat& frame,
                               double t_s) override {
    update::UpdateResult r;
    r.measurement.t_s = t_s;
    r.measurement.pose = p;
    r.measurement.R = geo::Mat6::Identity() * 1e-2;
    EXPECT_EQ(frame.size(), cv::Size(32, 24));
    return r;
  }
};
nav::MeasurerFactory echo_measure() {
  return [] { return std::make_unique<EchoMeasurer>(); };
}

ReplayConfig small_config(io::BadInputPolicy policy) {
  ReplayConfig c;
  c.navigator.filter = scenario().filter;
  c.navigator.has_image = true;  // measured by the stand-in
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
    EXPECT_EQ(e.partial().run.samples[0].status, nav::FrameOutcome::kAccepted);
  }
  {
    const io::Dataset d =
        io::load_dataset(dir.string(), small_config(io::BadInputPolicy::kSkip).data);
    ReplayEngine e(small_config(io::BadInputPolicy::kSkip), d, echo_measure());
    const ReplayResult r = e.run();
    ASSERT_EQ(r.run.samples.size(), 4u);
    EXPECT_EQ(r.run.samples[0].status, nav::FrameOutcome::kAccepted);
    EXPECT_EQ(r.run.samples[1].status, nav::FrameOutcome::kBadImage);
    EXPECT_EQ(r.run.samples[2].status, nav::FrameOutcome::kBadImage);
    EXPECT_EQ(r.run.samples[3].status, nav::FrameOutcome::kAccepted);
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
}  // namespace prenav::replay
