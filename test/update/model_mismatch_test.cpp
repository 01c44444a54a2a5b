// Gross model mismatch (the precontact_nav_mismatch stress scenario): frames of a third-party
// KC-135 (the FlightGear model in the shared folder, through config/models/kc135_flightgear.yaml),
// predictions rendered from our asset. With PRENAV_DUMP_DIR set the test also writes both
// renders at the same pose (and their difference) as PNGs, to check the sidecar's axes and
// origin by eye.
#include <prenav/filter/config.hpp>
#include <prenav/filter/consistency.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/update/image_update.hpp>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "update/test_poses.hpp"
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

using prenav::geo::kDegToRad;

namespace prenav::update {
namespace {

const std::string kSidecar =
    std::string(PRENAV_SOURCE_DIR) + "/config/models/kc135_flightgear.yaml";
const std::string kModelFile = std::string(PRENAV_SHARED_DIR) + "/models/flightgear-kc135/KC135.ac";

render::RendererConfig camera_config() {
  render::RendererConfig config;
  config.camera = testing::test_camera();
  config.near_m = 1.0;
  config.far_m = 500.0;
  return config;
}

// Pre-contact, the prediction 0.3 m / 0.3 deg off with a tracking prior of that size. The
// FlightGear airframe differs from ours by metres in what this camera sees (tail, fin,
// nacelles; both at the real span), so no search can be centimetre-accurate on it. What an
// update must be is honest: refuse the frame, or return a measurement whose covariance -
// R plus the consider share B P_cc B^T of a realistic calibration and model budget (the
// realistic scenarios') - covers its error. A confident wrong fix fails this test. The
// renders (PRENAV_DUMP_DIR) show the sidecar's axes and nose-tip origin right: both upright,
// seen from behind and below, boom on the centre line.
TEST(ModelMismatch, TheDirectSearchRefusesOrCoversTheError) {
  if (!std::filesystem::exists(kModelFile)) GTEST_SKIP() << kModelFile << " not present";
  const render::Mesh ours =
      render::load_model(std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml");
  const render::Mesh theirs = render::load_model(kSidecar);
  render::RendererConfig pc = camera_config();
  pc.geometry_outputs = true;
  RendererPyramid pyramid(pc, ours, {1, 2, 4});
  render::RendererConfig tc = camera_config();
  tc.max_tiles = 1;
  render::BatchRenderer truth_renderer(tc, theirs);
  const geo::RelativePose truth = testing::precontact_pose();
  const cv::Mat frame = truth_renderer.render({truth}).tile(0).clone();
  if (const char* dir = std::getenv("PRENAV_DUMP_DIR")) {
    const cv::Mat ours_at_truth = pyramid.levels()[0]->render({truth})[0].clone();
    cv::imwrite(std::string(dir) + "/mismatch_theirs.png", frame);
    cv::imwrite(std::string(dir) + "/mismatch_ours.png", ours_at_truth);
    cv::Mat diff;
    cv::absdiff(frame, ours_at_truth, diff);
    cv::imwrite(std::string(dir) + "/mismatch_diff.png", diff);
  }
  geo::Vec6 offset;
  offset << 0.3, -0.3, 0.3, 0.3 * kDegToRad, -0.3 * kDegToRad, 0.3 * kDegToRad;
  geo::Vec6 sigma;
  sigma << 0.3, 0.3, 0.3, 0.3 * kDegToRad, 0.3 * kDegToRad, 0.3 * kDegToRad;
  UpdateConfig cfg;
  cfg.search = SearchKind::kDirect;
  ImageUpdater updater(cfg, pyramid.levels());
  const UpdateResult r =
      updater.update(truth.boxplus(offset), sigma.cwiseAbs2().asDiagonal(), frame);
  std::printf("status %s corr %.3f unexplained %.3f reason '%s'\n", status_name(r.status),
              r.correlation, r.unexplained_fraction, r.reason.c_str());
  if (!r.ok()) return;  // refused: honest
  // The realistic scenarios' consider budget (config/scenarios/*_realistic.yaml).
  filter::ConsiderConfig c;
  c.boresight_sigma_rad = 0.05 * kDegToRad;
  c.focal_sigma = 0.002;
  c.principal_point_sigma_px = 0.5;
  c.distortion_sigma = 0.05;
  c.model_scale_sigma = 0.003;
  c.pose_bias_sigma << 0.031, 0.077, 0.099, 0.148 * kDegToRad, 0.085 * kDegToRad, 0.077 * kDegToRad;
  const geo::Mat6 S =
      r.measurement.R + r.measurement.B * c.covariance() * r.measurement.B.transpose();
  const geo::Vec6 e = r.measurement.pose.boxminus(truth);
  const double nees = e.dot(S.ldlt().solve(e));
  std::printf("error %.3f %.3f %.3f m %.3f %.3f %.3f deg, e^T S^-1 e %.1f\n", e(0), e(1), e(2),
              e(3) / kDegToRad, e(4) / kDegToRad, e(5) / kDegToRad, nees);
  // Accepted: the error must lie inside the 99.9% ellipsoid of its covariance (chi2(6)).
  EXPECT_LE(nees, filter::chi2_quantile(0.999, 6.0));
}

}  // namespace
}  // namespace prenav::update
