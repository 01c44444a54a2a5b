// Model mismatch (the precontact_nav_mismatch scenario): frames of a third-party KC-135 (the
// FlightGear model in the shared folder, through config/models/kc135_flightgear.yaml),
// predictions rendered from our asset. With PRENAV_DUMP_DIR set the test also writes both
// renders at the same pose (and their difference) as PNGs, to check the sidecar's axes and
// origin by eye.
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

// Pre-contact, the prediction 0.3 m / 0.3 deg off with a tracking prior of that size: the
// search must return a measurement biased by the size difference of the two models (bounds
// below), not a status (the filter would coast and diverge) and not a false match. The
// renders (PRENAV_DUMP_DIR) show the sidecar's axes and nose-tip origin right: both upright,
// seen from behind and below, boom on the centre line; the FlightGear tail, stabiliser and
// nacelles are larger and nearer the camera.
TEST(ModelMismatch, TrackingUpdateIsBiasedNotDivergent) {
  if (!std::filesystem::exists(kModelFile)) GTEST_SKIP() << kModelFile << " not present";
  const render::Mesh ours =
      render::load_model(std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml");
  const render::Mesh theirs = render::load_model(kSidecar);
  RendererPyramid pyramid(camera_config(), ours, {1, 2, 4});
  render::RendererConfig tc = camera_config();
  tc.max_tiles = 1;
  render::BatchRenderer truth_renderer(tc, theirs);
  const geo::RelativePose truth = testing::precontact_pose();
  const cv::Mat frame = truth_renderer.render({truth}).tile(0).clone();
  const cv::Mat ours_at_truth = pyramid.levels()[0]->render({truth})[0].clone();
  if (const char* dir = std::getenv("PRENAV_DUMP_DIR")) {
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
  // The occlusion check cannot tell an unmodelled airframe from an occluder: it refuses the
  // mismatched frame (the scenario precontact_nav_mismatch.yaml turns it off, as here).
  {
    ImageUpdater checked(UpdateConfig{}, pyramid.levels());
    const UpdateResult c =
        checked.update(truth.boxplus(offset), sigma.cwiseAbs2().asDiagonal(), frame);
    EXPECT_EQ(c.status, UpdateStatus::kOccluded) << status_name(c.status) << ": " << c.reason;
  }
  UpdateConfig cfg;
  cfg.occlusion.enabled = false;
  ImageUpdater updater(cfg, pyramid.levels());
  const UpdateResult r =
      updater.update(truth.boxplus(offset), sigma.cwiseAbs2().asDiagonal(), frame);
  std::printf("status %s corr %.3f reason '%s'\n", status_name(r.status), r.correlation,
              r.reason.c_str());
  ASSERT_TRUE(r.ok()) << r.reason;
  {
    const geo::Vec6 e = r.measurement.pose.boxminus(truth);
    std::printf("error %.3f %.3f %.3f m %.3f %.3f %.3f deg\n", e(0), e(1), e(2), e(3) / kDegToRad,
                e(4) / kDegToRad, e(5) / kDegToRad);
    // The FlightGear airframe is ~10% larger: seen at range rho it looks like ours at about
    // rho / 1.1, a bias along the boresight (camera z) of up to 10% of the range to the
    // middle of the airframe (the rotation pivot, ~41 m here), with the shape difference
    // absorbed by a tilt; across the boresight the two agree. Measured: 0.18, 0.01, -1.65 m,
    // -0.37, -0.86, -0.43 deg.
    const double range_m = (truth.s_c + truth.C_L_c * UpdateConfig{}.rotation_pivot_L_m).norm();
    EXPECT_LT(e.head<2>().norm(), 0.5);
    EXPECT_LT(std::abs(e(2)), 0.1 * range_m);
    EXPECT_LT(e.tail<3>().norm() / kDegToRad, 2.0);
  }
}

}  // namespace
}  // namespace prenav::update
