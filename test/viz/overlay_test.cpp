// The display writers (issue 24): the recorder forwards and records, the overlay video and
// PNGs are readable with one frame per frame added, the fitted model's edges lie on the
// tanker of the frame, and the MCAP bundle holds what the MCAP script reads. No test compares
// a picture pixel for pixel.
#include <prenav/render/model.hpp>
#include <prenav/viz/frame_recorder.hpp>
#include <prenav/viz/mcap_bundle.hpp>
#include <prenav/viz/overlay.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "render/test_support.hpp"
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <unistd.h>
#include <vector>

namespace {

namespace fs = std::filesystem;
using namespace prenav;

fs::path work_dir(const std::string& name) {
  const fs::path d = fs::path(PRENAV_BINARY_DIR) / "test_output" /
                     ("viz_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

const render::Mesh& tanker() {
  static const render::Mesh mesh = render::load_model(render::test::asset_sidecar());
  return mesh;
}

// An inner measurer that remembers its arguments and returns a fixed result.
class Stub final : public nav::FrameMeasurer {
 public:
  update::UpdateResult measure(const geo::RelativePose& predicted, const geo::Mat6& prior,
                               const cv::Mat& frame, double t_s) override {
    seen_pose = predicted;
    seen_prior = prior;
    seen_frame = frame;
    seen_t = t_s;
    return result;
  }
  update::UpdateResult result;
  geo::RelativePose seen_pose;
  geo::Mat6 seen_prior = geo::Mat6::Zero();
  cv::Mat seen_frame;
  double seen_t = -1.0;
};

TEST(FrameRecords, TakeFindsTheFrameOfItsCaptureTimeAndDropsOlderOnes) {
  viz::FrameRecords r;
  for (double t : {1.0, 2.0, 3.0}) {
    viz::MeasuredFrame m;
    m.t_s = t;
    r.put(std::move(m));
  }
  EXPECT_FALSE(r.take(2.5).has_value());  // no frame then
  // 1 ns off (a timestamp's round trip) still finds it.
  const auto two = r.take(2.0 + 1e-9);
  ASSERT_TRUE(two.has_value());
  EXPECT_EQ(two->t_s, 2.0);
  EXPECT_FALSE(r.take(1.0).has_value());  // older than the one taken: dropped with it
  EXPECT_TRUE(r.take(3.0).has_value());
  EXPECT_FALSE(r.take(3.0).has_value());  // taken once
}

TEST(RecordingMeasurer, ForwardsTheArgumentsAndReturnsTheResultUnchanged) {
  Stub inner;
  inner.result.status = update::UpdateStatus::kOk;
  inner.result.measurement.pose = render::test::nominal_pose();
  inner.result.measurement.R = geo::Mat6::Identity() * 0.01;
  inner.result.iterations = 7;
  auto records = std::make_shared<viz::FrameRecords>();
  viz::RecordingMeasurer rec(&inner, records);
  cv::Mat frame(256, 320, CV_8U, cv::Scalar(40));
  const geo::RelativePose prior = render::test::scattered_poses(1).front();
  const geo::Mat6 P = geo::Mat6::Identity() * 0.5;
  const update::UpdateResult r = rec.measure(prior, P, frame, 12.5);
  EXPECT_EQ(inner.seen_t, 12.5);
  EXPECT_EQ(inner.seen_frame.data, frame.data);  // the very frame, not a copy
  EXPECT_EQ((inner.seen_pose.s_c - prior.s_c).norm(), 0.0);
  EXPECT_EQ((inner.seen_prior - P).norm(), 0.0);
  EXPECT_EQ(r.iterations, 7);
  EXPECT_EQ((r.measurement.pose.s_c - inner.result.measurement.pose.s_c).norm(), 0.0);
  EXPECT_EQ((r.measurement.R - inner.result.measurement.R).norm(), 0.0);
  frame.setTo(200);  // the record keeps its own copy
  const auto m = records->take(12.5);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(cv::countNonZero(m->frame != 40), 0);
  EXPECT_EQ((m->prior.s_c - prior.s_c).norm(), 0.0);
  EXPECT_EQ((m->prior_cov - P).norm(), 0.0);
  EXPECT_TRUE(m->result.ok());
}

// The share of the pixels of exactly `colour` that lie within `px` of the mask's boundary.
double share_near_edge(const cv::Mat& picture, const cv::Scalar& colour, const cv::Mat& edge,
                       double px, int* count) {
  cv::Mat inv = edge == 0, dist;
  cv::distanceTransform(inv, dist, cv::DIST_L2, 3);
  cv::Mat is;
  cv::inRange(picture, colour, colour, is);
  *count = cv::countNonZero(is);
  if (*count == 0) return 0.0;
  return static_cast<double>(cv::countNonZero(is & (dist <= px))) / *count;
}

TEST(OverlayWriter, WritesOneVideoFrameAndOnePngPerFrameAndDrawsTheFitOnTheTanker) {
  const fs::path dir = work_dir("overlay");
  const render::RendererConfig cfg = render::test::small_config();
  render::RendererConfig truth_cfg = cfg;
  truth_cfg.max_tiles = 1;
  render::BatchRenderer truth(truth_cfg, tanker());
  const geo::RelativePose pose = render::test::nominal_pose();
  const cv::Mat raw = truth.render({pose}).tile(0).clone();

  viz::OverlayOptions o;
  o.dir = dir.string();
  o.pngs = true;
  o.scale = 2;
  viz::OverlayWriter w(tanker(), cfg, o);
  viz::MeasuredFrame m;
  m.frame = raw;
  m.prior = pose.boxplus((geo::Vec6() << 1.5, 0.0, 0.0, 0.0, 0.0, 0.0).finished());
  m.result.status = update::UpdateStatus::kOk;
  m.result.measurement.pose = pose;
  m.result.downweighted = cv::Mat::zeros(128, 160, CV_8U);
  m.result.downweighted(cv::Rect(10, 10, 8, 8)).setTo(255);
  viz::FrameStatus s;
  s.outcome = nav::FrameOutcome::kAccepted;
  s.nis = 4.2;
  constexpr int kFrames = 5;
  cv::Mat picture;
  for (int k = 0; k < kFrames; ++k) {
    s.t_s = k;
    w.note(k, 0.2, 0.1);
    picture = w.add(raw, &m, s);
  }
  s.outcome = nav::FrameOutcome::kRepeatedFrame;
  w.add(raw, nullptr, s);  // a frame the search never saw: the picture without edges
  w.close();
  EXPECT_EQ(w.frames(), kFrames + 1);
  const cv::Size size(2 * 320 + 320, 2 * 256 + 52);  // the image, the panel, the status bar
  EXPECT_EQ(picture.size(), size);

  cv::VideoCapture video(w.video_path());
  ASSERT_TRUE(video.isOpened()) << w.video_path();
  int read = 0;
  for (cv::Mat f; video.read(f); ++read) EXPECT_EQ(f.size(), size);
  EXPECT_EQ(read, kFrames + 1);
  for (int k = 0; k <= kFrames; ++k) {
    const cv::Mat png = cv::imread((dir / cv::format("frame_%06d.png", k)).string());
    EXPECT_EQ(png.size(), size) << k;
  }
  for (const auto& e : fs::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  }

  // The fit (the frame's own pose) is drawn on the frame's silhouette: its edge pixels lie
  // within 2 display pixels of the frame's outline (1 camera pixel at scale 2: the nearest
  // resize and the 1-pixel morphological gradient). The prior, 1.5 m off (about 6 camera
  // pixels at 85 m with fx 350), mostly is not.
  cv::Mat mask = raw > 0, big, edge;
  cv::resize(mask, big, cv::Size(640, 512), 0, 0, cv::INTER_NEAREST);
  cv::morphologyEx(big, edge, cv::MORPH_GRADIENT, cv::Mat());
  const cv::Mat image = picture(cv::Rect(0, 0, 640, 512));
  int n_fit = 0, n_prior = 0;
  const double fit = share_near_edge(image, cv::Scalar(60, 255, 60), edge, 2.0, &n_fit);
  const double prior = share_near_edge(image, cv::Scalar(0, 165, 255), edge, 2.0, &n_prior);
  EXPECT_GT(n_fit, 500);
  EXPECT_GT(n_prior, 200);
  EXPECT_GT(fit, 0.98);
  EXPECT_LT(prior, 0.6);
  // The down-weighted block (8 x 8 pixels of the half-resolution level: 32 x 32 on display,
  // from 40) is tinted magenta over the black sky; the sky beside it is not.
  cv::Mat inside, beside;
  cv::inRange(image(cv::Rect(44, 44, 24, 24)), cv::Scalar(100, 0, 100), cv::Scalar(255, 30, 255),
              inside);
  EXPECT_EQ(cv::countNonZero(inside), 24 * 24);
  cv::inRange(image(cv::Rect(80, 44, 24, 24)), cv::Scalar(1, 0, 1), cv::Scalar(255, 255, 255),
              beside);
  EXPECT_EQ(cv::countNonZero(beside), 0);
}

TEST(McapBundle, HoldsTheRowsTheMeshAndTheFramesTheScriptReads) {
  const fs::path dir = work_dir("bundle") / "run.mcap.parts";
  const render::RendererConfig cfg = render::test::small_config();
  filter::CameraMount mount;
  mount.p_c_W_m = geo::Vec3(5.0, 0.0, 0.3);
  {
    viz::McapBundle b(dir.string(), "unit", tanker(), cfg.camera, mount, "truth");
    const cv::Mat frame(256, 320, CV_8U, cv::Scalar(30));
    const cv::Mat overlay(100, 120, CV_8UC3, cv::Scalar(0, 0, 200));
    EXPECT_EQ(b.frame(frame, overlay), 0);
    EXPECT_EQ(b.frame(frame, overlay), 1);
    eval::RunSample sample;  // errors and sigmas zero, protection levels NaN
    for (int k = 0; k < 3; ++k) {
      viz::BundleRow r;
      r.t_ns = 1'000'000'000LL * (k + 1);
      r.estimate.p_LW_W_m = geo::Vec3(40.0 + k, 1.0, -10.0);
      r.estimate.cov_W = geo::Mat6::Identity() * 0.04;
      r.frame = k < 2 ? k : -1;
      r.status.t_s = k;
      r.status.outcome = k < 2 ? nav::FrameOutcome::kAccepted : nav::FrameOutcome::kNone;
      r.sample = &sample;
      b.row(r);
    }
    b.finish();
  }
  std::ifstream rows(dir / "rows.jsonl");
  std::vector<nlohmann::json> j;
  for (std::string line; std::getline(rows, line);) j.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(j.size(), 3u);
  EXPECT_EQ(j[0]["t_ns"].get<long long>(), 1'000'000'000LL);
  EXPECT_EQ(j[1]["estimate"]["p_LW_W_m"][0].get<double>(), 41.0);
  EXPECT_EQ(j[0]["estimate"]["cov_W"].size(), 36u);
  EXPECT_EQ(j[0]["estimate"]["q_L_W"][3].get<double>(), 1.0);  // identity: w = 1
  EXPECT_TRUE(j[0]["truth"].is_null());
  EXPECT_TRUE(j[0]["nis"].is_null());  // NaN is written as null
  EXPECT_TRUE(j[0]["pl_W_m"][0].is_null());
  EXPECT_EQ(j[1]["frame"].get<int>(), 1);
  EXPECT_TRUE(j[2]["frame"].is_null());
  EXPECT_EQ(j[0]["outcome"].get<std::string>(), "ok");
  std::ifstream mesh_file(dir / "mesh.json");
  const nlohmann::json mesh = nlohmann::json::parse(mesh_file);
  EXPECT_EQ(mesh["positions_L_m"].size(), 3 * tanker().positions_L.size());
  EXPECT_EQ(mesh["indices"].size(), tanker().indices.size());
  std::ifstream meta_file(dir / "meta.json");
  const nlohmann::json meta = nlohmann::json::parse(meta_file);
  EXPECT_EQ(meta["camera"]["width_px"].get<int>(), 320);
  EXPECT_EQ(meta["camera_mount"]["p_c_W_m"][0].get<double>(), 5.0);
  EXPECT_EQ(meta["receiver_source"].get<std::string>(), "truth");
  EXPECT_EQ(cv::imread((dir / "images" / "cam_000001.png").string(), cv::IMREAD_UNCHANGED).size(),
            cv::Size(320, 256));
  EXPECT_EQ(cv::imread((dir / "images" / "overlay_000001.jpg").string()).size(),
            cv::Size(120, 100));
}

}  // namespace
