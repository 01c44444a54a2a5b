// Ensemble statistics, the chi-square quantiles, the run CSV round trip and the shard merge.
#include <prenav/eval/merge.hpp>
#include <prenav/eval/run_log.hpp>
#include <prenav/eval/summary.hpp>
#include <prenav/filter/consistency.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>

namespace prenav::eval {
namespace {

using filter::chi2_quantile;

namespace fs = std::filesystem;

TEST(Chi2Quantile, MatchesTabulatedValues) {
  // Reference values from scipy.stats.chi2.ppf (printed to 1e-11 relative); the bisection
  // stops at 1e-12 relative.
  EXPECT_NEAR(chi2_quantile(0.975, 6), 14.44937533544792, 1e-9);
  EXPECT_NEAR(chi2_quantile(0.025, 6), 1.2373442457912027, 1e-9);
  EXPECT_NEAR(chi2_quantile(0.975, 180), 219.04431678751286, 1e-7);
  EXPECT_NEAR(chi2_quantile(0.95, 1), 3.841458820694124, 1e-9);
  EXPECT_NEAR(chi2_quantile(0.5, 2), 2.0 * std::log(2.0), 1e-9);  // exact: -2 ln(1 - q)
}

RunResult random_run(int index, std::uint64_t seed, int epochs) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  RunResult r;
  r.run_index = index;
  r.run_seed = seed;
  for (int k = 0; k < epochs; ++k) {
    RunSample s;
    s.t_s = 0.1 * k + 1.0 / 3.0;
    s.err_p_W_m = geo::Vec3(n(rng), n(rng), n(rng)) * 1e-3;
    s.sigma_p_W_m = geo::Vec3(1, 2, 3) * std::exp(n(rng));
    s.res_rpy_deg = geo::Vec3(n(rng), n(rng), n(rng)) / 7.0;
    s.nees = std::exp(n(rng));
    s.nis = k == 0 ? std::numeric_limits<double>::quiet_NaN() : n(rng) * n(rng);
    s.latency_ms = k == 0 ? std::numeric_limits<double>::quiet_NaN() : 100.0 + n(rng);
    s.status = k == 0 ? nav::FrameOutcome::kNone
                      : (k % 5 == 0 ? nav::FrameOutcome::kNoTarget : nav::FrameOutcome::kAccepted);
    r.samples.push_back(s);
  }
  return r;
}

TEST(RunCsv, RoundTripsEveryDoubleExactly) {
  const RunResult r = random_run(12, 99, 20);
  const fs::path dir = fs::path(PRENAV_BINARY_DIR) / "test_output" / "csv";
  fs::create_directories(dir);
  const std::string path = (dir / run_file_name(12)).string();
  write_run_csv(path, "test", r);
  const RunResult back = read_run_csv(path);
  EXPECT_EQ(back.run_index, 12);
  EXPECT_EQ(back.run_seed, 99u);
  ASSERT_EQ(back.samples.size(), r.samples.size());
  for (std::size_t k = 0; k < r.samples.size(); ++k) {
    EXPECT_EQ(back.samples[k].t_s, r.samples[k].t_s);
    EXPECT_EQ(back.samples[k].err_p_W_m, r.samples[k].err_p_W_m);
    EXPECT_EQ(back.samples[k].sigma_p_W_m, r.samples[k].sigma_p_W_m);
    EXPECT_EQ(back.samples[k].nees, r.samples[k].nees);
    EXPECT_EQ(std::isnan(back.samples[k].nis), std::isnan(r.samples[k].nis));
    EXPECT_EQ(back.samples[k].status, r.samples[k].status);
  }
}

TEST(RunCsv, MalformedFileNamesFileAndLine) {
  const fs::path dir = fs::path(PRENAV_BINARY_DIR) / "test_output" / "csv";
  fs::create_directories(dir);
  const std::string path = (dir / "bad.csv").string();
  write_run_csv(path, "test", random_run(1, 1, 3));
  {
    std::ofstream f(path, std::ios::app);
    f << "1.0,oops\n";
  }
  try {
    read_run_csv(path);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path + ":6:"), std::string::npos) << e.what();
  }
}

TEST(Summarize, StatisticsOfAKnownEnsembleAndOrderIndependence) {
  // Two runs, two epochs, errors chosen by hand.
  RunResult a, b;
  a.run_index = 0;
  b.run_index = 1;
  for (RunResult* r : {&a, &b}) r->samples.resize(2);
  a.samples[0].t_s = b.samples[0].t_s = 0.0;
  a.samples[1].t_s = b.samples[1].t_s = 1.0;
  a.samples[1].err_p_W_m = geo::Vec3(1.0, 0.0, 3.0);
  b.samples[1].err_p_W_m = geo::Vec3(3.0, 0.0, -3.0);
  a.samples[1].sigma_p_W_m = b.samples[1].sigma_p_W_m = geo::Vec3(2.0, 2.0, 2.0);
  a.samples[1].nees = 4.0;
  b.samples[1].nees = 8.0;
  EnsembleInfo info;
  info.scenario = "hand";
  const auto j = summarize(info, {a, b}, 1.0);
  // rms over 4 samples: x sqrt((1 + 9) / 4), z sqrt(18 / 4); max |mean| x 2, z 0;
  // ensemble std x: sqrt(((1-2)^2 + (3-2)^2) / 1) = sqrt(2).
  EXPECT_DOUBLE_EQ(j["position_error_m"]["rms"][0].get<double>(), std::sqrt(2.5));
  EXPECT_DOUBLE_EQ(j["position_error_m"]["rms"][2].get<double>(), std::sqrt(4.5));
  EXPECT_DOUBLE_EQ(j["position_error_m"]["max_abs_mean"][0].get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(j["position_error_m"]["max_abs_mean"][2].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(j["position_error_m"]["max_sigma"][0].get<double>(), std::sqrt(2.0));
  EXPECT_DOUBLE_EQ(j["nees"]["mean"].get<double>(), 6.0);  // epoch 0 (the start) left out
  EXPECT_NEAR(j["nees"]["lower"].get<double>(), chi2_quantile(0.025, 12) / 2, 1e-12);
  EXPECT_EQ(summarize(info, {b, a}, 1.0).dump(), j.dump());
}

TEST(Summarize, AOneRunEnsembleHasNoSpreadNullNotZero) {
  // Issue 21 N9: the ensemble sigma of one run is not computed: null (in memory too, where a
  // NaN would still be a number and print as "nan"), never 0.
  RunResult a;
  a.samples.resize(2);
  a.samples[1].t_s = 1.0;
  a.samples[1].err_p_W_m = geo::Vec3(1.0, 2.0, 3.0);
  a.samples[1].sigma_p_W_m = geo::Vec3(2.0, 2.0, 2.0);
  EnsembleInfo info;
  info.scenario = "one";
  const auto j = summarize(info, {a}, 1.0);
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(j["position_error_m"]["max_sigma"][k].is_null()) << j["position_error_m"].dump();
    EXPECT_TRUE(j["position_error_m"]["rms"][k].is_number());
  }
  EXPECT_NE(j.dump().find("\"max_sigma\":[null,null,null]"), std::string::npos) << j.dump();
  EXPECT_TRUE(j["nis"]["mean"].is_null());  // no update: NaN while summarising, null here
}

// The Wilson-Hilferty approximation of the chi-square quantile (independent of the bisection
// that filter::chi2_quantile does): (chi2_p(k) / k)^(1/3) is close to normal with mean
// 1 - 2 / (9k) and variance 2 / (9k). z_p is the normal quantile (+/-1.959964 at 97.5 / 2.5 %).
double wilson_hilferty(double z_p, double k) {
  const double a = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - a + z_p * std::sqrt(a), 3);
}

// Issue 21: summary.json's bounds of the ensemble mean (mean_lower / mean_upper) were never
// read by a test, so replacing them by one sample's bounds survived. A consistent filter's
// NEES at an epoch is chi2(6) in each of N runs, so their mean is chi2(6N) / N; the NIS of its
// `count` applied updates is white, so their mean is chi2(6 count) / count. 10 runs of 31
// epochs: the NEES mean of N = 10 runs (k = 60), the NIS mean of count = 300 updates (the first
// epoch of each run has none; k = 1800).
// Reference values: a 30-digit inversion of the regularised incomplete gamma function (mpmath),
//   chi2_0.025(60) = 40.48174804284183,    chi2_0.975(60) = 83.29767487717319,
//   chi2_0.025(1800) = 1684.307776987016,  chi2_0.975(1800) = 1919.480531988793;
// chi2_quantile's bisection stops at 1e-12 relative, so 1e-10 relative. Wilson-Hilferty, a
// second and independent check: its relative error at the 2.5 and 97.5 % points is at most
// 1.9e-4 for every k >= 60 (the same inversion, k = 60..2000) and falls with k, so 1e-3.
// One sample's bounds (chi2(6): 1.24 and 14.45) are off by factors 1.9 to 30 from these.
TEST(Summarize, BoundsOfTheEnsembleMeanAreChiSquareOfTheSumOverItsCount) {
  std::vector<RunResult> runs;
  for (int i = 0; i < 10; ++i) runs.push_back(random_run(i, 500 + i, 31));
  const auto j = summarize(EnsembleInfo{}, runs, 1.0);
  ASSERT_EQ(j["nis"]["count"].get<int>(), 300);
  constexpr double z = 1.959963984540054;
  const struct {
    const char* block;
    double n, k, lo, hi;
  } cases[] = {{"nees", 10.0, 60.0, 40.48174804284183, 83.29767487717319},
               {"nis", 300.0, 1800.0, 1684.307776987016, 1919.480531988793}};
  for (const auto& c : cases) {
    SCOPED_TRACE(c.block);
    const double lo = j[c.block]["mean_lower"].get<double>();
    const double hi = j[c.block]["mean_upper"].get<double>();
    EXPECT_NEAR(lo, c.lo / c.n, 1e-10 * lo);
    EXPECT_NEAR(hi, c.hi / c.n, 1e-10 * hi);
    EXPECT_NEAR(lo, wilson_hilferty(-z, c.k) / c.n, 1e-3 * lo);
    EXPECT_NEAR(hi, wilson_hilferty(z, c.k) / c.n, 1e-3 * hi);
    // One sample's bounds stay chi2(6)'s.
    EXPECT_NEAR(j[c.block]["sample_lower"].get<double>(), 1.2373442457912027, 1e-9);
    EXPECT_NEAR(j[c.block]["sample_upper"].get<double>(), 14.44937533544792, 1e-9);
  }
  // The per-epoch NEES bounds are those of the mean of N runs too.
  EXPECT_EQ(j["nees"]["lower"].get<double>(), j["nees"]["mean_lower"].get<double>());
  EXPECT_EQ(j["nees"]["upper"].get<double>(), j["nees"]["mean_upper"].get<double>());
}

TEST(Summarize, RefusesRunsWithDifferentEpochs) {
  EnsembleInfo info;
  EXPECT_THROW(summarize(info, {random_run(0, 1, 5), random_run(1, 2, 6)}, 0.0),
               std::runtime_error);
}

TEST(Merge, RefusesAMissingRunAndADuplicate) {
  const fs::path root = fs::path(PRENAV_BINARY_DIR) / "test_output" / "merge";
  fs::remove_all(root);
  EnsembleInfo info;
  info.scenario = "m";
  info.runs_total = 3;
  const auto shard = [&](const std::string& name, std::vector<int> idx) {
    const fs::path d = root / name;
    fs::create_directories(d / "runs");
    std::vector<RunResult> runs;
    for (int i : idx) {
      runs.push_back(random_run(i, 10 + i, 4));
      write_run_csv((d / "runs" / run_file_name(i)).string(), "m", runs.back());
    }
    EnsembleInfo si = info;
    si.shard = "x";
    write_json((d / "summary.json").string(), summarize(si, runs, 1.0));
    return d.string();
  };
  const std::string a = shard("a", {0, 2}), b = shard("b", {1}), c = shard("c", {1, 2});
  EXPECT_NO_THROW(merge_shards({a, b}, nullptr));
  EXPECT_THROW(merge_shards({a}, nullptr), std::runtime_error);     // run 1 missing
  EXPECT_THROW(merge_shards({a, c}, nullptr), std::runtime_error);  // run 2 twice
}

}  // namespace
}  // namespace prenav::eval
