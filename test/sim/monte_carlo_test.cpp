// The CI ensemble (issue 6): 3 runs x 10 s of the default scenario with the image pipeline;
// its errors stay inside the filter's covariance bounds; the same seed reproduces it; two
// shards merged equal the unsharded ensemble.
#include <prenav/eval/merge.hpp>
#include <prenav/eval/summary.hpp>
#include <prenav/filter/consistency.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/sim/monte_carlo.hpp>
#include <prenav/sim/scenario.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <string>

using prenav::geo::kPi;

namespace prenav::sim {
namespace {

namespace fs = std::filesystem;
using eval::EnsembleInfo;
using eval::merge_shards;
using eval::run_file_name;
using eval::RunResult;
using eval::RunSample;
using eval::summarize;
using eval::write_json;
using eval::write_run_csv;

std::vector<std::string> dirs() { return {std::string(PRENAV_SOURCE_DIR) + "/config"}; }

Scenario short_scenario(SensorKind sensor) {
  Scenario s = read_scenario(
      std::string(PRENAV_SOURCE_DIR) + "/config/scenarios/precontact_nav.yaml", dirs());
  s.duration_s = 10.0;
  s.runs = 3;
  s.seed = 7;
  s.sensor = sensor;
  return s;
}

// The summary without its two measured wall times (update_latency_ms, wall_s).
nlohmann::json deterministic(nlohmann::json j) {
  j.erase("update_latency_ms");
  j.erase("wall_s");
  return j;
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(PRENAV_BINARY_DIR) / "test_output" / name;
  fs::remove_all(d);
  fs::create_directories(d / "runs");
  return d;
}

// Writes the runs and a shard summary the way prenav_sim does.
void write_output(const fs::path& dir, const Scenario& s, const std::vector<RunResult>& runs,
                  const std::string& shard) {
  for (const RunResult& r : runs)
    write_run_csv((dir / "runs" / run_file_name(r.run_index)).string(), s.name, r);
  EnsembleInfo info = ensemble_info(s);
  info.shard = shard;
  write_json((dir / "summary.json").string(), summarize(info, runs, 1.0));
}

TEST(MonteCarloImage, ShortEnsembleErrorsInsideFilterBoundsAndShardsMergeExactly) {
  const Scenario s = short_scenario(SensorKind::kImage);
  const MonteCarlo mc(s);
  const std::vector<RunResult> all = mc.run_all({0, 1, 2}, 2);
  ASSERT_EQ(all.size(), 3u);

  // Every relative position error inside 4 filter sigmas at every logged epoch: for a
  // consistent Gaussian filter a 4-sigma excursion has probability 6e-5 per sample, ~0.7% over
  // the 3 runs x 11 epochs x 3 axes here (a fixed seed makes the outcome reproducible). An
  // inconsistent filter (R or Q too small, a biased image update) exceeds it at once.
  int updates = 0;
  double nis_sum = 0.0;
  for (const RunResult& r : all) {
    ASSERT_EQ(r.samples.size(), 11u);  // t0 and ten 1 Hz updates
    for (const RunSample& x : r.samples) {
      for (int a = 0; a < 3; ++a) {
        EXPECT_LE(std::abs(x.err_p_W_m(a)), 4.0 * x.sigma_p_W_m(a))
            << "run " << r.run_index << " t " << x.t_s << " axis " << a;
      }
      if (x.status != nav::FrameOutcome::kNone) {
        ++updates;
        EXPECT_EQ(x.status, nav::FrameOutcome::kAccepted)
            << "run " << r.run_index << " t " << x.t_s;
        EXPECT_TRUE(std::isfinite(x.nis));
        nis_sum += x.nis;
      }
    }
  }
  EXPECT_EQ(updates, 30);
  // The 30 NIS of a consistent filter are independent chi2(6) draws: their sum is chi2(180),
  // its mean within the chi2 quantiles 0.005 and 0.995 of 180, over 30: [4.45, 7.84].
  const double nis_mean = nis_sum / updates;
  EXPECT_GT(nis_mean, filter::chi2_quantile(0.005, 6.0 * updates) / updates);
  EXPECT_LT(nis_mean, filter::chi2_quantile(0.995, 6.0 * updates) / updates);

  const EnsembleInfo info = ensemble_info(s);
  const nlohmann::json whole = summarize(info, all, 1.0);

  // Shard 0/2 = runs {0, 2} and 1/2 = {1}, each run again on one thread (so this also checks
  // that a run does not depend on the thread, the order or the other runs), written to CSV
  // and merged from the files.
  const fs::path d0 = fresh_dir("shard0"), d1 = fresh_dir("shard1");
  write_output(d0, s, mc.run_all(shard_runs(3, 0, 2), 1), "0/2");
  write_output(d1, s, mc.run_all(shard_runs(3, 1, 2), 1), "1/2");
  const nlohmann::json merged = merge_shards({d0.string(), d1.string()}, nullptr);
  EXPECT_EQ(deterministic(merged).dump(), deterministic(whole).dump());
}

TEST(MonteCarloSynthetic, SameSeedGivesIdenticalSummaryAndOtherSeedDiffers) {
  Scenario s = short_scenario(SensorKind::kSynthetic);
  s.duration_s = 5.0;
  const EnsembleInfo info = ensemble_info(s);
  const nlohmann::json a = summarize(info, MonteCarlo(s).run_all({0, 1, 2}, 2), 1.0);
  const nlohmann::json b = summarize(info, MonteCarlo(s).run_all({0, 1, 2}, 1), 2.0);
  EXPECT_EQ(deterministic(a).dump(), deterministic(b).dump());
  s.seed = 8;
  const nlohmann::json c = summarize(ensemble_info(s), MonteCarlo(s).run_all({0, 1, 2}, 2), 1.0);
  EXPECT_NE(c["position_error_m"]["rms"].dump(), a["position_error_m"]["rms"].dump());
}

TEST(MonteCarloSynthetic, FreeInertialHasNoUpdates) {
  Scenario s = short_scenario(SensorKind::kNone);
  s.duration_s = 3.0;
  s.log_rate_hz = 1.0;
  const RunResult r = MonteCarlo(s).run(0);
  ASSERT_EQ(r.samples.size(), 4u);
  for (const RunSample& x : r.samples) {
    EXPECT_EQ(x.status, nav::FrameOutcome::kNone);
    EXPECT_TRUE(std::isnan(x.nis));
  }
}

TEST(MonteCarloSynthetic, InitialErrorIsDrawnWithTheConfiguredSigma) {
  // 5 m East and 2 deg roll on the lead (section 4.2.2). Northward flight: the East error is
  // the wing-body y error at t0. Over 200 runs the sample std of a N(0, 5^2) draw is within
  // 5 * (1 +/- 3 / sqrt(2 * 200)) = 5 +/- 0.75 m (3 sigma of the std estimator).
  Scenario s = short_scenario(SensorKind::kNone);
  s.duration_s = 0.05;
  s.initial_error.lead_position_ned_sigma_m = geo::Vec3(0.0, 5.0, 0.0);
  s.initial_error.lead_rpy_sigma_rad = geo::Vec3(2.0 * kPi / 180.0, 0.0, 0.0);
  const MonteCarlo mc(s);
  double sq = 0.0, sq_x = 0.0;
  const int n = 200;
  for (int r = 0; r < n; ++r) {
    const RunSample x = mc.run(r).samples.front();  // a copy: the RunResult is a temporary
    sq += x.err_p_W_m.y() * x.err_p_W_m.y();
    sq_x += x.err_p_W_m.x() * x.err_p_W_m.x();
    // P0 enlarged to match: the roll sigma of the relative attitude is at least 2 deg.
    EXPECT_GE(x.sigma_att_W_deg.x(), 2.0);
  }
  EXPECT_NEAR(std::sqrt(sq / n), 5.0, 0.75);
  EXPECT_LT(std::sqrt(sq_x / n), 1e-6);  // nothing drawn along x
}

TEST(Shards, AreDisjointAndCoverEveryRun) {
  std::set<int> all;
  std::size_t total = 0;
  for (int i = 0; i < 4; ++i) {
    for (int r : shard_runs(30, i, 4)) all.insert(r);
    total += shard_runs(30, i, 4).size();
  }
  EXPECT_EQ(total, 30u);
  EXPECT_EQ(all.size(), 30u);
  EXPECT_EQ(*all.rbegin(), 29);
  EXPECT_THROW(shard_runs(30, 4, 4), std::invalid_argument);
  EXPECT_NE(run_seed(1, 0), run_seed(1, 1));
  EXPECT_NE(run_seed(1, 0), run_seed(2, 0));
}

}  // namespace
}  // namespace prenav::sim
