// Tiles per second of the batch renderer, render plus readback, with the shipped tanker, for
// N = 13 and 49 poses at 320x256 and 640x512 (llvmpipe uses every core unless LP_NUM_THREADS
// says otherwise). Results go in README; nothing here asserts a time.
#include <prenav/render/batch_renderer.hpp>

#include <Eigen/Geometry>
#include <benchmark/benchmark.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <string>

namespace {

using prenav::render::BatchRenderer;
using prenav::render::RendererConfig;

const prenav::render::Mesh& tanker() {
  static const auto mesh =
      prenav::render::load_model(std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml");
  return mesh;
}

RendererConfig camera(int width, int height) {
  RendererConfig c;
  c.camera = {0.5 * width / 0.4663,
              0.5 * width / 0.4663,
              0.5 * (width - 1),
              0.5 * (height - 1),
              width,
              height};  // 50 deg horizontal field of view
  return c;
}

BatchRenderer& renderer(int width, int height, int tiles_per_draw = 0) {
  static std::map<std::pair<int, int>, std::unique_ptr<BatchRenderer>> cache;
  auto& r = cache[{width, tiles_per_draw}];
  if (!r) {
    RendererConfig c = camera(width, height);
    c.tiles_per_draw = tiles_per_draw;
    r = std::make_unique<BatchRenderer>(c, tanker());
  }
  return *r;
}

// Pre-contact-like poses: nose 75 m ahead, seen from below and behind, scattered +-2 m, +-4 deg.
std::vector<prenav::geo::RelativePose> poses(int n) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  prenav::geo::Mat3 C0;
  C0 << 0, 1, 0, 0, 0, 1, 1, 0, 0;
  std::vector<prenav::geo::RelativePose> out;
  for (int k = 0; k < n; ++k) {
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.07 * u(rng), Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.35 + 0.07 * u(rng), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(0.07 * u(rng), Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    out.push_back({prenav::geo::Vec3(2 * u(rng), -13.0 + 2 * u(rng), 75.0 + 2 * u(rng)), C0 * R});
  }
  return out;
}

void BM_BatchRender(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int width = static_cast<int>(state.range(1));
  const int height = static_cast<int>(state.range(2));
  BatchRenderer& r = renderer(width, height, static_cast<int>(state.range(3)));
  const auto p = poses(n);
  for (auto _ : state) {
    const auto& atlas = r.render(p);
    benchmark::DoNotOptimize(atlas.image().data);
  }
  state.counters["tiles_per_s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(r.context().description());
}

// For comparison: the same tiles one render call (one draw, one readback) each.
void BM_OneCallPerTile(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  BatchRenderer& r = renderer(static_cast<int>(state.range(1)), static_cast<int>(state.range(2)));
  const auto p = poses(n);
  for (auto _ : state) {
    for (const auto& pose : p) benchmark::DoNotOptimize(r.render({pose}).image().data);
  }
  state.counters["tiles_per_s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate);
}
// The third-party FlightGear KC-135 (5.8k triangles, not declared closed, so no culling): the
// model the naive-loop figure was measured with. Skipped when ../shared is absent.
void BM_BatchRenderFlightGear(benchmark::State& state) {
  const std::string ac =
      std::string(PRENAV_SOURCE_DIR) + "/../shared/models/flightgear-kc135/KC135.ac";
  if (!std::filesystem::exists(ac)) {
    state.SkipWithError("../shared/models/flightgear-kc135/KC135.ac absent");
    return;
  }
  const std::string sidecar =
      (std::filesystem::temp_directory_path() / "prenav_bench_kc135.yaml").string();
  std::ofstream(sidecar) << "model: " << ac
                         << "\nmetres_per_unit: 1.0\naxes_L: \"-x -z -y\"\n"
                            "origin_rule: forward_most_vertex\n";
  const int n = static_cast<int>(state.range(0));
  BatchRenderer r(camera(static_cast<int>(state.range(1)), static_cast<int>(state.range(2))),
                  prenav::render::load_model(sidecar));
  const auto p = poses(n);
  for (auto _ : state) benchmark::DoNotOptimize(r.render(p).image().data);
  state.counters["tiles_per_s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_BatchRenderFlightGear)
    ->Args({13, 320, 256})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK(BM_OneCallPerTile)->Args({13, 320, 256})->Unit(benchmark::kMillisecond)->UseRealTime();

// Args: tiles, width, height, tiles per draw (0: one draw)
BENCHMARK(BM_BatchRender)
    ->Args({13, 320, 256, 0})
    ->Args({13, 320, 256, 1})
    ->Args({13, 320, 256, 4})
    ->Args({49, 320, 256, 0})
    ->Args({49, 320, 256, 1})
    ->Args({49, 320, 256, 4})
    ->Args({13, 640, 512, 0})
    ->Args({13, 640, 512, 1})
    ->Args({49, 640, 512, 0})
    ->Args({49, 640, 512, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
