// Image update latency (issue 5): every search at pre-contact and contact, 320x256 frames
// rendered from the model at the truth pose, predictions 2 m / 2 deg off in every axis.
// Counters: tiles (renders) and render calls per update, iterations, and the errors of the
// result (position norm in m, attitude angle in deg), averaged over the runs.
// Counters p50_ms and p95_ms: median and 95th percentile of the update latency over the
// benchmark's iterations. Run with LP_NUM_THREADS=2 (llvmpipe on 2 cores) and
// --benchmark_min_time=<s> to get enough updates for the p95.
#include "../update/test_poses.hpp"

#include <prenav/render/batch_renderer.hpp>
#include <prenav/update/image_update.hpp>
#include <prenav/vision/metrics.hpp>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <memory>
#include <vector>

namespace prenav::update {
namespace {

using testing::kDeg;

struct Rig {
  render::Mesh mesh;
  std::unique_ptr<RendererPyramid> pyramid;
};

Rig& rig() {
  static Rig* r = [] {
    auto* rig = new Rig;
    rig->mesh = render::load_model(std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml");
    render::RendererConfig config;
    config.camera = testing::test_camera();
    rig->pyramid =
        std::make_unique<RendererPyramid>(config, rig->mesh, std::vector<int>{1, 2, 4});
    return rig;
  }();
  return *r;
}

geo::RelativePose truth_of(int position) {
  return position == 0 ? testing::precontact_pose() : testing::contact_pose();
}

void BM_Render13(benchmark::State& state) {
  PoseRenderer& r = *rig().pyramid->levels()[state.range(0)];
  const std::vector<geo::RelativePose> poses(state.range(1), testing::precontact_pose());
  for (auto _ : state) benchmark::DoNotOptimize(r.render(poses));
}
BENCHMARK(BM_Render13)->ArgsProduct({{0, 1, 2}, {1, 7, 13}})->Unit(benchmark::kMillisecond)->UseRealTime();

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

void BM_ImageUpdate(benchmark::State& state) {
  UpdateConfig cfg;
  cfg.search = static_cast<SearchKind>(state.range(0));
  const geo::RelativePose truth = truth_of(static_cast<int>(state.range(1)));
  ImageUpdater updater(cfg, rig().pyramid->levels());
  const cv::Mat frame = rig().pyramid->levels()[0]->render({truth})[0].clone();
  geo::Vec6 sigma;
  sigma << 2.5, 2.5, 2.5, 2.5 * kDeg, 2.5 * kDeg, 2.5 * kDeg;
  const geo::Mat6 P = sigma.cwiseAbs2().asDiagonal();
  const geo::RelativePose predicted = truth.boxplus(testing::test_offset());
  double tiles = 0, calls = 0, iterations = 0, err_m = 0, err_deg = 0, failures = 0, n = 0;
  std::vector<double> latency_ms;
  for (auto _ : state) {
    const UpdateResult r = updater.update(predicted, P, frame);
    latency_ms.push_back(r.latency_s * 1e3);
    n += 1;
    tiles += r.tiles_rendered;
    calls += r.render_calls;
    iterations += r.iterations;
    if (!r.ok()) {
      failures += 1;
      continue;
    }
    const geo::Vec6 e = truth.boxminus(r.measurement.pose);
    err_m += e.head<3>().norm();
    err_deg += e.tail<3>().norm() / kDeg;
  }
  const double ok = std::max(1.0, n - failures);
  std::sort(latency_ms.begin(), latency_ms.end());
  const auto quantile = [&](double q) {
    return latency_ms[std::min(latency_ms.size() - 1,
                               static_cast<std::size_t>(q * (latency_ms.size() - 1) + 0.5))];
  };
  state.counters["p50_ms"] = quantile(0.5);
  state.counters["p95_ms"] = quantile(0.95);
  state.counters["tiles"] = tiles / n;
  state.counters["calls"] = calls / n;
  state.counters["iter"] = iterations / n;
  state.counters["err_m"] = err_m / ok;
  state.counters["err_deg"] = err_deg / ok;
  state.counters["fail"] = failures / n;
  state.SetLabel(std::string(search_name(cfg.search)) +
                 (state.range(1) == 0 ? " precontact" : " contact"));
}
BENCHMARK(BM_ImageUpdate)
    ->ArgsProduct({{0, 1, 2}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace prenav::update
