// Fault injection (issue 8.3): the faults mapping's validation, the per-frame fault draw, the
// frame corruptions, and short ensembles per fault type (the image pipeline for blank and
// occluded frames; the synthetic sensor, which is fast, for stale frames, dropouts and large
// initial errors).
#include <prenav/eval/summary.hpp>
#include <prenav/io/config.hpp>
#include <prenav/sim/faults.hpp>
#include <prenav/sim/monte_carlo.hpp>
#include <prenav/sim/scenario.hpp>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

namespace prenav::sim {
namespace {

using io::ConfigError;
using io::ConfigNode;

FaultConfig read(const std::string& text, double duration_s = 60.0) {
  return read_fault_config(ConfigNode::load_string(text, "f.yaml").child("faults"), duration_s);
}

void expect_error(const std::string& text, int line, const std::string& key,
                  const std::string& what) {
  try {
    read(text);
    ADD_FAILURE() << "no ConfigError for\n" << text;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(SimFaults, ReadsEveryFault) {
  const FaultConfig c = read(
      "faults:\n  start_s: 5\n  blank: {probability: 0.1, level: 3}\n"
      "  occlusion: {probability: 0.2, kind: boom, size_px: 20}\n"
      "  stale: {probability: 0.3, age_s: 2}\n"
      "  image_dropout: {start_s: 20, duration_s: 10}\n"
      "  imu_dropout: {start_s: 30, duration_s: 1}\n");
  EXPECT_DOUBLE_EQ(c.start_s, 5.0);
  EXPECT_DOUBLE_EQ(c.blank_probability, 0.1);
  EXPECT_DOUBLE_EQ(c.blank_level, 3.0);
  EXPECT_EQ(c.occluder, FaultConfig::Occluder::kBoom);
  EXPECT_DOUBLE_EQ(c.occlusion_size_px, 20.0);
  EXPECT_DOUBLE_EQ(c.occlusion_level, 40.0);  // the boom's default
  EXPECT_DOUBLE_EQ(c.stale_age_s, 2.0);
  EXPECT_TRUE(c.image_dropout.contains(20.0));
  EXPECT_FALSE(c.image_dropout.contains(30.0));
  EXPECT_DOUBLE_EQ(c.imu_dropout.end_s(), 31.0);
  EXPECT_TRUE(c.any());
  EXPECT_FALSE(read("faults: {}\n").any());
}

TEST(SimFaults, ValidationNamesFileLineAndKey) {
  expect_error("faults:\n  blank: {probability: 1.5}\n", 2, "faults.blank.probability",
               "must be in [0, 1]");
  expect_error("faults:\n  blnk: {probability: 0.5}\n", 2, "faults.blnk", "did you mean 'blank'?");
  expect_error("faults:\n  occlusion: {probability: 0.1, kind: sun}\n", 2, "faults.occlusion.kind",
               "must be one of glare, boom");
  expect_error("faults:\n  stale: {probability: 0.1}\n", 2, "faults.stale.age_s",
               "missing required key");
  expect_error("faults:\n  image_dropout: {start_s: 20, duration_s: ten}\n", 2,
               "faults.image_dropout.duration_s", "expected a number");
  expect_error("faults:\n  image_dropout: {start_s: 90, duration_s: 1}\n", 2,
               "faults.image_dropout.start_s", "must be in [0, 60]");
  expect_error("faults:\n  blank: {probability: 0.6}\n  stale: {probability: 0.6, age_s: 1}\n", 3,
               "faults.stale", "sum to at most 1");
  expect_error("faults:\n  occlusion: {probability: 0.1, level: 300}\n", 2,
               "faults.occlusion.level", "[0, 255]");
}

TEST(SimFaults, DrawFollowsTheProbabilitiesAndTheWindow) {
  // 20000 frames at p = 0.1, 0.2, 0.3: each count's binomial sigma is at most
  // sqrt(2e4 0.3 0.7) = 65; the bound is 4 sigma.
  FaultConfig c;
  c.start_s = 1.0;
  c.blank_probability = 0.1;
  c.occlusion_probability = 0.2;
  c.stale_probability = 0.3;
  c.image_dropout = {100.0, 10.0};
  std::mt19937_64 rng(8);
  int n[5] = {0, 0, 0, 0, 0};
  const int frames = 20000;
  for (int i = 0; i < frames; ++i) ++n[static_cast<int>(draw_frame_fault(c, 2.0, rng))];
  EXPECT_NEAR(n[static_cast<int>(FrameFault::kBlank)], 0.1 * frames, 4 * 65);
  EXPECT_NEAR(n[static_cast<int>(FrameFault::kOccluded)], 0.2 * frames, 4 * 65);
  EXPECT_NEAR(n[static_cast<int>(FrameFault::kStale)], 0.3 * frames, 4 * 65);
  EXPECT_EQ(n[static_cast<int>(FrameFault::kDropout)], 0);
  EXPECT_EQ(draw_frame_fault(c, 0.5, rng), FrameFault::kNone);       // before start_s
  EXPECT_EQ(draw_frame_fault(c, 105.0, rng), FrameFault::kDropout);  // inside the window
  EXPECT_NE(draw_frame_fault(c, 110.0, rng), FrameFault::kDropout);  // the window is half-open
  for (FrameFault f : {FrameFault::kNone, FrameFault::kBlank, FrameFault::kOccluded,
                       FrameFault::kStale, FrameFault::kDropout}) {
    EXPECT_EQ(fault_from_name(fault_name(f)), f);
  }
  EXPECT_TRUE(corrupted(FrameFault::kStale));
  EXPECT_FALSE(corrupted(FrameFault::kDropout));
}

TEST(SimFaults, CorruptionsChangeTheFrameAsDescribed) {
  cv::Mat f(100, 120, CV_8UC1, cv::Scalar(50));
  cv::Mat b = f.clone();
  blank_frame(b, 7.0);
  EXPECT_EQ(cv::countNonZero(b != 7), 0);

  cv::Mat g = f.clone();
  glare_blob(g, {60.0, 50.0}, 20.0, 255.0);
  EXPECT_EQ(g.at<std::uint8_t>(50, 60), 255);
  EXPECT_EQ(g.at<std::uint8_t>(50, 79), 255);  // inside the radius
  EXPECT_EQ(g.at<std::uint8_t>(50, 90), 50);   // beyond radius + soft edge (25 px)
  const int inner = cv::countNonZero(g == 255);
  // The saturated disc's area is pi r^2 = 1257 px (plus the rim pixels that round up).
  EXPECT_NEAR(inner, 3.14159 * 20 * 20, 0.1 * 3.14159 * 20 * 20);

  cv::Mat m = f.clone();
  boom_bar(m, {60.0, -1.0}, {60.0, 99.0}, 10.0, 0.0);
  EXPECT_EQ(m.at<std::uint8_t>(0, 60), 0);
  EXPECT_EQ(m.at<std::uint8_t>(99, 60), 0);
  EXPECT_EQ(m.at<std::uint8_t>(50, 20), 50);
}

// ---- short ensembles -------------------------------------------------------------------------

std::vector<std::string> dirs() { return {std::string(PRENAV_SOURCE_DIR) + "/config"}; }

Scenario scenario(const std::string& file, double duration_s, int runs, SensorKind sensor) {
  Scenario s = read_scenario(std::string(PRENAV_SOURCE_DIR) + "/config/" + file, dirs());
  s.duration_s = duration_s;
  s.runs = runs;
  s.seed = 11;
  s.sensor = sensor;
  return s;
}

std::vector<eval::RunResult> run_all(const Scenario& s) {
  const MonteCarlo mc(s);
  std::vector<int> idx;
  for (int r = 0; r < s.runs; ++r) idx.push_back(r);
  return mc.run_all(idx, 2);
}

nlohmann::json integrity(const Scenario& s, const std::vector<eval::RunResult>& runs) {
  return eval::summarize(ensemble_info(s), runs, 0.0)["integrity"];
}

// Every frame the fault corrupted was refused (not "ok"), none diverged.
void expect_corrupted_refused(const Scenario& s, const std::vector<eval::RunResult>& runs,
                              FrameFault fault) {
  int corrupted_frames = 0;
  for (const eval::RunResult& r : runs) {
    for (const eval::RunSample& x : r.samples) {
      if (x.fault != fault) continue;
      ++corrupted_frames;
      EXPECT_NE(x.status, nav::FrameOutcome::kAccepted)
          << fault << " frame accepted, run " << r.run_index << " t " << x.t_s;
    }
  }
  EXPECT_GT(corrupted_frames, 0) << "the ensemble drew no " << fault << " frame";
  const nlohmann::json i = integrity(s, runs);
  EXPECT_EQ(i["divergent_runs"].get<int>(), 0) << i.dump(2);
  EXPECT_EQ(i["corrupted_accepted"].get<int>(), 0) << i.dump(2);
}

TEST(SimFaultEnsemble, BlankImageFramesAreRefused) {
  Scenario s = scenario("faults_blank.yaml", 8.0, 2, SensorKind::kImage);
  s.faults.start_s = 2.0;
  s.faults.blank_probability = 0.5;
  expect_corrupted_refused(s, run_all(s), FrameFault::kBlank);
}

// Partly occluded frames: the image update's occlusion check (vision/occlusion.hpp) must
// refuse every one (issue 8: 100% of corrupted frames gated) - before this check a glare blob
// biased the pose by ~6 sigma while the NIS gate passed it - and must not refuse the clean
// frames between them: a correct match leaves no region wider than the opening unexplained,
// so every clean frame is accepted except by the NIS gate's 0.1% (none expected in ~20).
void expect_occlusions_refused(const Scenario& s) {
  const std::vector<eval::RunResult> runs = run_all(s);
  expect_corrupted_refused(s, runs, FrameFault::kOccluded);
  int occluded = 0, clean = 0, clean_accepted = 0;
  for (const eval::RunResult& r : runs) {
    for (const eval::RunSample& x : r.samples) {
      if (x.fault == eval::FrameFault::kOccluded) {
        occluded += x.status == nav::FrameOutcome::kOccluded;
      } else if (x.fault == eval::FrameFault::kNone && x.status != nav::FrameOutcome::kNone) {
        ++clean;
        clean_accepted += x.status == nav::FrameOutcome::kAccepted;
      }
    }
  }
  EXPECT_GT(occluded, 0) << "no frame was refused by the occlusion check itself";
  EXPECT_GT(clean, 0);
  EXPECT_EQ(clean_accepted, clean) << "the occlusion check refused clean frames";
}

TEST(SimFaultEnsemble, GlareFramesAreRefused) {
  Scenario s = scenario("faults_glare.yaml", 8.0, 2, SensorKind::kImage);
  s.faults.start_s = 2.0;
  s.faults.occlusion_probability = 0.5;
  expect_occlusions_refused(s);
}

TEST(SimFaultEnsemble, BoomFramesAreRefused) {
  Scenario s = scenario("faults_boom.yaml", 8.0, 2, SensorKind::kImage);
  s.faults.start_s = 2.0;
  s.faults.occlusion_probability = 0.5;
  expect_occlusions_refused(s);
}

TEST(SimFaultEnsemble, StaleImageFramesAreRefusedAsRepeats) {
  // A stale frame is a stuck buffer delivering an earlier frame again, bit for bit; the
  // repeated-frame check refuses it before the search, whatever the pose did meanwhile (in
  // the pre-contact hold it barely moves, and the NIS gate alone would pass it).
  Scenario s = scenario("faults_stale.yaml", 10.0, 2, SensorKind::kImage);
  s.faults.start_s = 4.0;
  s.faults.stale_probability = 0.5;
  const std::vector<eval::RunResult> runs = run_all(s);
  expect_corrupted_refused(s, runs, FrameFault::kStale);
  for (const eval::RunResult& r : runs) {
    for (const eval::RunSample& x : r.samples) {
      if (x.fault == eval::FrameFault::kStale) {
        EXPECT_EQ(x.status, nav::FrameOutcome::kRepeatedFrame) << "t " << x.t_s;
      } else if (x.fault == eval::FrameFault::kNone && x.status != nav::FrameOutcome::kNone) {
        EXPECT_NE(x.status, nav::FrameOutcome::kRepeatedFrame);
      }
    }
  }
}

TEST(SimFaultEnsemble, StaleSyntheticMeasurementsDuringTheTransitionAreGated) {
  // During the transition the wing closes at up to ~0.4 m/s: a 3 s old pose is ~1 m off,
  // 10-20 sigma of the synthetic sensor; the NIS gate must refuse every one.
  Scenario s = scenario("faults_stale.yaml", 40.0, 3, SensorKind::kSynthetic);
  s.faults.start_s = 25.0;  // the fast part of the transition (15 s to 45 s)
  s.faults.stale_probability = 0.3;
  const std::vector<eval::RunResult> runs = run_all(s);
  expect_corrupted_refused(s, runs, FrameFault::kStale);
  for (const eval::RunResult& r : runs) {
    for (const eval::RunSample& x : r.samples) {
      if (x.fault == eval::FrameFault::kStale) {
        EXPECT_EQ(x.status, nav::FrameOutcome::kGated);
      }
    }
  }
}

TEST(SimFaultEnsemble, ImageDropoutRecoversInsideOneSigmaWithinFiveSeconds) {
  // 10 s without measurements; after it the errors must be back inside 1 sigma within 5 s
  // (issue 8's target), in summarize's ensemble sense: every axis's RMS error over the 10
  // runs inside the 97.5 % bound of the RMS of 10 consistent errors.
  Scenario s = scenario("faults_image_dropout.yaml", 40.0, 10, SensorKind::kSynthetic);
  const std::vector<eval::RunResult> runs = run_all(s);
  int dropped = 0;
  for (const eval::RunResult& r : runs) {
    for (const eval::RunSample& x : r.samples) {
      if (x.fault == eval::FrameFault::kDropout) {
        ++dropped;
        EXPECT_EQ(x.status, nav::FrameOutcome::kDropout);
        EXPECT_TRUE(x.t_s - r.samples.front().t_s >= 20.0 - 1e-9);
        EXPECT_TRUE(x.t_s - r.samples.front().t_s < 30.0);
      }
    }
  }
  EXPECT_EQ(dropped, 10 * 10);  // 1 Hz, 10 s, 10 runs
  const nlohmann::json i = integrity(s, runs);
  ASSERT_TRUE(i["image_dropout_recovery_s"].is_number()) << i.dump(2);
  EXPECT_LE(i["image_dropout_recovery_s"].get<double>(), 5.0) << i.dump(2);
  EXPECT_EQ(i["divergent_runs"].get<int>(), 0) << i.dump(2);
}

TEST(SimFaultEnsemble, ImuDropoutDoesNotDiverge) {
  Scenario s = scenario("faults_imu_dropout.yaml", 40.0, 5, SensorKind::kSynthetic);
  s.faults.imu_dropout = {20.0, 1.0};
  const std::vector<eval::RunResult> with = run_all(s);
  s.faults.imu_dropout = {};
  const std::vector<eval::RunResult> without = run_all(s);
  // The dropout changes the estimate (the fault is really injected) ...
  bool differs = false;
  for (std::size_t k = 0; k < with[0].samples.size(); ++k) {
    differs = differs || with[0].samples[k].est_p_W_m != without[0].samples[k].est_p_W_m;
  }
  EXPECT_TRUE(differs);
  // ... and the filter survives it.
  EXPECT_EQ(integrity(s, with)["divergent_runs"].get<int>(), 0);
}

TEST(SimFaultEnsemble, LargeInitialErrorsConverge) {
  Scenario s = scenario("faults_initial_error.yaml", 30.0, 5, SensorKind::kSynthetic);
  const std::vector<eval::RunResult> runs = run_all(s);
  EXPECT_EQ(integrity(s, runs)["divergent_runs"].get<int>(), 0);
  EXPECT_GT(s.initial_error.lead_position_ned_sigma_m.minCoeff(), 9.9);
}

TEST(SimFaultEnsemble, LargeInitialErrorsAreAcquiredFromImages) {
  // The image pipeline from 10 m / 5 deg per axis (faults_initial_error.yaml): the prediction
  // often shows no tanker at all. These four runs must acquire within their first three
  // frames, and none may diverge - the re-pointing of an out-of-view prediction and the
  // iterated EKF update under test. (In the 30-run ensemble of that file 28 runs acquire; runs
  // 11 and 13 never do - README, Robustness - a known defect this test does not cover.)
  Scenario s = scenario("faults_initial_error.yaml", 12.0, 4, SensorKind::kImage);
  const std::vector<eval::RunResult> runs = run_all(s);
  for (const eval::RunResult& r : runs) {
    double first_ok = -1.0;
    for (const eval::RunSample& x : r.samples) {
      if (x.status == nav::FrameOutcome::kAccepted) {
        first_ok = x.t_s - r.samples.front().t_s;
        break;
      }
    }
    EXPECT_GE(first_ok, 0.0) << "run " << r.run_index << " never acquired";
    EXPECT_LE(first_ok, 3.0 + 1e-3) << "run " << r.run_index;
  }
  EXPECT_EQ(integrity(s, runs)["divergent_runs"].get<int>(), 0);
}

TEST(SimFaultEnsemble, ScenarioWithoutFaultsIsUnchangedByTheFaultStream) {
  // Faults draw from their own stream: a zero-probability fault mapping reproduces the
  // fault-free runs bit for bit.
  Scenario s = scenario("faults_blank.yaml", 10.0, 2, SensorKind::kSynthetic);
  s.faults = FaultConfig{};
  const std::vector<eval::RunResult> a = run_all(s);
  s.faults.blank_probability = 0.0;
  s.faults.image_dropout = {50.0, 1.0};  // any() true, but outside the run
  const std::vector<eval::RunResult> b = run_all(s);
  for (std::size_t k = 0; k < a[1].samples.size(); ++k) {
    EXPECT_EQ(a[1].samples[k].est_p_W_m, b[1].samples[k].est_p_W_m);
  }
}

}  // namespace
}  // namespace prenav::sim
