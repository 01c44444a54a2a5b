// Image update latency (issue 5): every search at pre-contact and contact, 320x256 frames
// rendered from the model at the truth pose, in two regimes (acquisition, tracking; see
// BM_ImageUpdate).
// Counters: tiles (renders) and render calls per update, iterations, and the errors of the
// result (position norm in m, attitude angle in deg), averaged over the runs.
// Counters p50_ms and p95_ms: median and 95th percentile of the update latency over the
// benchmark's iterations. Run with LP_NUM_THREADS=2 (llvmpipe on 2 cores) and
// --benchmark_min_time=<s> to get enough updates for the p95.
#include <prenav/geo/units.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/update/image_update.hpp>
#include <prenav/vision/metrics.hpp>

#include <benchmark/benchmark.h>

#include "../update/test_poses.hpp"
#include <algorithm>
#include <cmath>
#include <memory>
#include <numeric>
#include <random>
#include <vector>

using prenav::geo::kDegToRad;

namespace prenav::update {
namespace {

struct Rig {
  render::Mesh mesh;
  std::unique_ptr<RendererPyramid> pyramid;
};

// The atlas searches' pyramid (full resolution, 1/2, 1/4), or the direct search's: the
// realistic scenarios' levels 1/8, 1/4, 1/2 with geometry outputs.
Rig& rig(bool direct = false) {
  static Rig* rigs[2] = {nullptr, nullptr};
  Rig*& r = rigs[direct ? 1 : 0];
  if (r == nullptr) {
    r = new Rig;
    r->mesh = render::load_model(std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml");
    render::RendererConfig config;
    config.camera = testing::test_camera();
    config.geometry_outputs = direct;
    r->pyramid = std::make_unique<RendererPyramid>(
        config, r->mesh, direct ? std::vector<int>{2, 4, 8} : std::vector<int>{1, 2, 4});
  }
  return *r;
}

// The realistic scenarios' direct search (config/scenarios/*_realistic.yaml).
UpdateConfig direct_config() {
  UpdateConfig c;
  c.search = SearchKind::kDirect;
  c.gauss_newton.downscales = {8, 4, 2};
  c.gauss_newton.max_iterations = {8, 6, 8};
  c.gauss_newton.blur_sigma_px = {2.0, 1.5, 1.0};
  c.gauss_newton.prealign_min_sigma_m = 0.5;
  return c;
}

geo::RelativePose truth_of(int position) {
  return position == 0 ? testing::precontact_pose() : testing::contact_pose();
}

void BM_Render13(benchmark::State& state) {
  PoseRenderer& r = *rig().pyramid->levels()[state.range(0)];
  const std::vector<geo::RelativePose> poses(state.range(1), testing::precontact_pose());
  for (auto _ : state) benchmark::DoNotOptimize(r.render(poses));
}
BENCHMARK(BM_Render13)
    ->ArgsProduct({{0, 1, 2}, {1, 7, 13}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_Score13(benchmark::State& state) {
  PoseRenderer& r = *rig().pyramid->levels()[state.range(0)];
  const std::vector<geo::RelativePose> poses(13, testing::precontact_pose());
  std::vector<cv::Mat> tiles;
  for (const cv::Mat& t : r.render(poses)) tiles.push_back(t.clone());
  vision::MetricConfig m;
  const vision::FeatureImage ref = vision::make_feature(tiles[0], m);
  std::vector<vision::FeatureImage> f;
  for (auto _ : state) benchmark::DoNotOptimize(vision::score_tiles(tiles, ref, m, &f));
}
BENCHMARK(BM_Score13)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// Regimes (range 2): 0 "acquisition", the tests' prediction 2 m / 2 deg off in every axis
// with a 2.5 m / 2.5 deg prior; 1 "tracking", the EKF's steady state in the sim: prediction
// errors drawn from a 0.1 m / 0.2 deg prior (fixed seed, a new draw every update) with that
// prior as the covariance. Tracking is the real-time regime (the EKF updates on its prior).
void BM_ImageUpdate(benchmark::State& state) {
  const bool direct = static_cast<SearchKind>(state.range(0)) == SearchKind::kDirect;
  UpdateConfig cfg = direct ? direct_config() : UpdateConfig{};
  cfg.search = static_cast<SearchKind>(state.range(0));
  const geo::RelativePose truth = truth_of(static_cast<int>(state.range(1)));
  const bool tracking = state.range(2) == 1;
  ImageUpdater updater(cfg, rig(direct).pyramid->levels());
  // The frame at full resolution (the atlas rig's finest level).
  const cv::Mat frame = rig().pyramid->levels()[0]->render({truth})[0].clone();
  const double sigma_m = tracking ? 0.1 : 2.5, sigma_deg = tracking ? 0.2 : 2.5;
  geo::Vec6 sigma;
  sigma << sigma_m, sigma_m, sigma_m, sigma_deg * kDegToRad, sigma_deg * kDegToRad,
      sigma_deg * kDegToRad;
  const geo::Mat6 P = sigma.cwiseAbs2().asDiagonal();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  double tiles = 0, calls = 0, iterations = 0, err_m = 0, err_deg = 0, failures = 0, n = 0;
  double render_ms = 0, readback_ms = 0, score_ms = 0;
  std::vector<double> latency_ms, errors_m, errors_deg;
  for (auto _ : state) {
    geo::Vec6 offset = testing::test_offset();
    if (tracking) {
      for (int k = 0; k < 6; ++k) offset(k) = sigma(k) * normal(rng);
    }
    const UpdateResult r = updater.update(truth.boxplus(offset), P, frame);
    latency_ms.push_back(r.latency_s * 1e3);
    n += 1;
    tiles += r.tiles_rendered;
    render_ms += r.render_s * 1e3;
    readback_ms += r.readback_s * 1e3;
    score_ms += r.score_s * 1e3;
    calls += r.render_calls;
    iterations += r.iterations;
    if (!r.ok()) {
      failures += 1;
      continue;
    }
    const geo::Vec6 e = truth.boxminus(r.measurement.pose);
    err_m += e.head<3>().norm();
    err_deg += e.tail<3>().norm() / kDegToRad;
    errors_m.push_back(e.head<3>().norm());
    errors_deg.push_back(e.tail<3>().norm() / kDegToRad);
  }
  const double ok = std::max(1.0, n - failures);
  const auto quantile = [](std::vector<double> v, double q) -> double {
    if (v.empty()) return std::nan("");
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))];
  };
  state.counters["p50_ms"] = quantile(latency_ms, 0.5);
  state.counters["p95_ms"] = quantile(latency_ms, 0.95);
  state.counters["tiles"] = tiles / n;
  // The direct search's breakdown per update (means): the draw, the readback, the scoring
  // (photometric fit, Jacobian, normal equations) and the rest, the solve (steps, region of
  // interest, R and consider sensitivities, occlusion check).
  if (direct) {
    state.counters["render_ms"] = render_ms / n;
    state.counters["readback_ms"] = readback_ms / n;
    state.counters["score_ms"] = score_ms / n;
    state.counters["solve_ms"] = std::accumulate(latency_ms.begin(), latency_ms.end(), 0.0) / n -
                                 (render_ms + readback_ms + score_ms) / n;
  }
  state.counters["calls"] = calls / n;
  state.counters["iter"] = iterations / n;
  state.counters["err_m"] = err_m / ok;
  state.counters["err_deg"] = err_deg / ok;
  state.counters["err95_m"] = quantile(errors_m, 0.95);
  state.counters["err95_deg"] = quantile(errors_deg, 0.95);
  state.counters["fail"] = failures / n;
  state.SetLabel(std::string(search_name(cfg.search)) +
                 (state.range(1) == 0 ? " precontact" : " contact") +
                 (tracking ? " tracking" : " acquisition"));
}
// Args: search (0 thesis, 1 gauss_newton, 2 sigma_point, 3 direct), position (0 pre-contact,
// 1 contact), regime (0 acquisition, 1 tracking).
BENCHMARK(BM_ImageUpdate)
    ->ArgsProduct({{0, 1, 2, 3}, {0, 1}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace prenav::update
