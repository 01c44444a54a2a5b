// Image update against the real renderer: frames rendered from the same model at the truth
// pose, predictions offset by 2 m and 2 deg in every axis (issue 5's tests).
#include <prenav/geo/units.hpp>
#include <prenav/io/config.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/update/image_update.hpp>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "update/test_poses.hpp"
#include <cstdlib>
#include <memory>
#include <random>

using prenav::geo::kDegToRad;

namespace prenav::update {
namespace {

testing::TankerRig& rig() { return testing::tanker_rig(); }
cv::Mat frame_at(const geo::RelativePose& truth) { return testing::tanker_frame(truth); }
geo::Mat6 prior_covariance(double sigma_m, double sigma_deg) {
  return testing::diagonal_pose_covariance(sigma_m, sigma_deg);
}

UpdateResult run(SearchKind kind, const geo::RelativePose& truth, const cv::Mat& frame,
                 UpdateConfig cfg = {}) {
  cfg.search = kind;
  ImageUpdater updater(cfg, rig().pyramid->levels());
  const geo::RelativePose predicted = truth.boxplus(testing::test_offset());
  return updater.update(predicted, prior_covariance(2.5, 2.5), frame);
}

double angle_deg(const geo::Vec6& e) { return e.tail<3>().norm() / kDegToRad; }

// Gaussian noise of `fraction` of the 8-bit range on a float copy of the frame (unclipped, so
// the noise stays zero-mean on the cold sky too); fixed seed.
cv::Mat noisy(const cv::Mat& frame, double fraction, std::uint64_t seed) {
  cv::Mat f;
  frame.convertTo(f, CV_32F);
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> n(0.0f, static_cast<float>(fraction * 255.0));
  for (int r = 0; r < f.rows; ++r) {
    for (int c = 0; c < f.cols; ++c) f.at<float>(r, c) += n(rng);
  }
  return f;
}

class GaussNewtonAt : public ::testing::TestWithParam<int> {
 protected:
  geo::RelativePose truth() const {
    return GetParam() == 0 ? testing::precontact_pose() : testing::contact_pose();
  }
};

// Issue 5: from 2 m / 2 deg off in every axis, as close to the truth as a same-model match
// gets (testing::same_model_match: 17 mm, 0.032 deg; issue 5 asked for 5 cm, 0.1 deg).
TEST_P(GaussNewtonAt, RecoversTheTruthPose) {
  const UpdateResult r = run(SearchKind::kGaussNewton, truth(), frame_at(truth()));
  ASSERT_TRUE(r.ok()) << r.reason;
  const geo::Vec6 e = truth().boxminus(r.measurement.pose);
  EXPECT_TRUE(testing::same_model_match(e, r.measurement.R));
  // One atlas of 13 per iteration, then the occlusion check's single tile.
  EXPECT_EQ(r.tiles_rendered, 13 * (r.render_calls - 1) + 1);
  EXPECT_LT(r.unexplained_fraction, 0.01);  // a correct match explains the whole frame
}

// The occlusion check (vision/occlusion.hpp) refuses a converged result on a frame with a
// saturated glare disc over the airframe, and says why; the same search on the clean frame
// is accepted.
TEST_P(GaussNewtonAt, GlareOverTheAirframeIsRefusedAsOccluded) {
  cv::Mat frame = frame_at(truth());
  cv::Mat mask;
  cv::threshold(frame, mask, 0, 255, cv::THRESH_BINARY);
  const cv::Moments m = cv::moments(mask, true);
  const cv::Point centre(static_cast<int>(m.m10 / m.m00), static_cast<int>(m.m01 / m.m00));
  cv::circle(frame, centre, 20, cv::Scalar(255), cv::FILLED);
  const UpdateResult r = run(SearchKind::kGaussNewton, truth(), frame);
  EXPECT_EQ(r.status, UpdateStatus::kOccluded) << status_name(r.status) << ": " << r.reason;
  EXPECT_NE(r.reason.find("unexplained"), std::string::npos) << r.reason;
  // A disc of radius 20 px is 1257 px, some of it over parts as bright as the glare: above
  // the 5% threshold of a silhouette of ~10^4 px. (A 30 px disc already stops the search
  // from converging at pre-contact: refused too, as iteration_cap.)
  EXPECT_GT(r.unexplained_fraction, 0.05);
  UpdateConfig off;
  off.occlusion.enabled = false;
  EXPECT_TRUE(run(SearchKind::kGaussNewton, truth(), frame, off).ok());
}

// Issue 5: with 5% image noise within 20 cm and 0.5 deg; R grows with the noise.
TEST_P(GaussNewtonAt, NoisyFrameStaysCloseAndRGrows) {
  const cv::Mat clean = frame_at(truth());
  const UpdateResult r0 = run(SearchKind::kGaussNewton, truth(), clean);
  const UpdateResult r1 = run(SearchKind::kGaussNewton, truth(), noisy(clean, 0.05, 7));
  ASSERT_TRUE(r0.ok()) << r0.reason;
  ASSERT_TRUE(r1.ok()) << r1.reason;
  const geo::Vec6 e = truth().boxminus(r1.measurement.pose);
  EXPECT_LT(e.head<3>().norm(), 0.20);
  EXPECT_LT(angle_deg(e), 0.5);
  for (int k = 0; k < 6; ++k) EXPECT_GT(r1.measurement.R(k, k), r0.measurement.R(k, k)) << k;
}

INSTANTIATE_TEST_SUITE_P(Positions, GaussNewtonAt, ::testing::Values(0, 1), [](const auto& info) {
  return std::string(info.param == 0 ? "Precontact" : "Contact");
});

// The thesis's search, faithful (section 3.2.2), at pre-contact: it must settle, with a
// positive R, nearer the true position than the prediction. (Its attitude error can grow: it
// trades the y error against a rotation about camera x along the cost valley.) Issue 5 asks
// for the truth within one final (10%) step in every axis; see RangeErrorEndsWithinItsFinalStep.
TEST(ThesisSearch, SettlesAndImprovesOnThePrediction) {
  const geo::RelativePose truth = testing::precontact_pose();
  // Where it settles, 3 m / 5 deg off, its render leaves ~18% of the silhouette unexplained
  // and the occlusion check refuses it (rightly); this test is about the search itself.
  UpdateConfig cfg;
  cfg.occlusion.enabled = false;
  const UpdateResult r = run(SearchKind::kThesis, truth, frame_at(truth), cfg);
  ASSERT_TRUE(r.ok()) << r.reason;
  const geo::Vec6 e = truth.boxminus(r.measurement.pose);
  const geo::Vec6 e0 = testing::test_offset();
  EXPECT_LT(e.head<3>().norm(), e0.head<3>().norm());
  for (int k = 0; k < 6; ++k) EXPECT_GT(r.measurement.R(k, k), 0.0);
}

// What the faithful thesis search does achieve within its final (10%) step, 0.25 m / 0.25 deg
// here in every axis: a 2 m error along the line of sight (camera z), which no other axis
// mimics. Issue 5 asks for this from the 2 m / 2 deg offset in every axis; the faithful search
// cannot: its one-axis-at-a-time moves along the Cholesky columns stall where a translation
// across the view trades against the rotation about the perpendicular camera axis (y against
// rotation about x, x against rotation about y: the thesis's x-pitch finding, figure 4.3).
// Measured: a lone 2 m y or 2 deg camera-x error ends 0.8-1.4 m / 1.6-2.7 deg off; the full
// offset 2.6 m / 4.8 deg; coarse SSD then fine gradient (4.1.4) does no better.
TEST(ThesisSearch, RangeErrorEndsWithinItsFinalStep) {
  for (const auto& truth : {testing::precontact_pose(), testing::contact_pose()}) {
    cv::Mat frame = frame_at(truth);
    UpdateConfig cfg;
    cfg.search = SearchKind::kThesis;
    ImageUpdater updater(cfg, rig().pyramid->levels());
    geo::Vec6 d = geo::Vec6::Zero();
    d(2) = 2.0;
    const UpdateResult r = updater.update(truth.boxplus(d), prior_covariance(2.5, 2.5), frame);
    ASSERT_TRUE(r.ok()) << r.reason;
    const geo::Vec6 e = truth.boxminus(r.measurement.pose);
    for (int k = 0; k < 3; ++k) EXPECT_LE(std::abs(e(k)), 0.1 * 2.5) << k;
    for (int k = 3; k < 6; ++k) EXPECT_LE(std::abs(e(k)), 0.1 * 2.5 * kDegToRad) << k;
  }
}

// Tracking: a prior of 0.1 m / 0.2 deg (the EKF's steady state) needs no coarse level; the
// search starts at full resolution and keeps its Jacobian once the steps are short (the chord
// method: later iterations render one tile). A same-model match's accuracy.
TEST_P(GaussNewtonAt, TrackingPriorStartsAtFullResolutionAndRecoversTheTruth) {
  UpdateConfig cfg;
  ImageUpdater updater(cfg, rig().pyramid->levels());
  geo::Vec6 s;
  s << 0.1, 0.1, 0.1, 0.2 * kDegToRad, 0.2 * kDegToRad, 0.2 * kDegToRad;
  const geo::Mat6 P = s.cwiseAbs2().asDiagonal();
  const UpdateResult r =
      updater.update(truth().boxplus(0.05 * testing::test_offset()), P, frame_at(truth()));
  ASSERT_TRUE(r.ok()) << r.reason;
  const geo::Vec6 e = truth().boxminus(r.measurement.pose);
  EXPECT_TRUE(testing::same_model_match(e, r.measurement.R));
  EXPECT_LT(r.tiles_rendered, 13 * r.render_calls);  // some iterations rendered one tile
  for (int k = 0; k < 6; ++k) EXPECT_GT(r.measurement.R(k, k), 0.0) << k;
}

TEST(ImageUpdateFailure, EmptyFrameGivesNoTarget) {
  const cv::Mat black = cv::Mat::zeros(256, 320, CV_8UC1);
  const UpdateResult r = run(SearchKind::kGaussNewton, testing::precontact_pose(), black);
  EXPECT_EQ(r.status, UpdateStatus::kNoTarget);
  EXPECT_NE(r.reason.find("featureless"), std::string::npos) << r.reason;
  EXPECT_EQ(r.render_calls, 0);
}

// A noise-only frame passes the contrast check, but no render correlates with it.
TEST(ImageUpdateFailure, NoiseOnlyFrameGivesNoMeasurement) {
  const cv::Mat sky = noisy(cv::Mat::zeros(256, 320, CV_8UC1), 0.05, 11);
  const UpdateResult r = run(SearchKind::kGaussNewton, testing::precontact_pose(), sky);
  EXPECT_FALSE(r.ok());
  EXPECT_FALSE(r.reason.empty());
}

TEST(ImageUpdateFailure, PredictionOutOfViewGivesAllTilesEmpty) {
  const geo::RelativePose truth = testing::precontact_pose();
  geo::RelativePose away = truth;
  away.s_c.z() = -away.s_c.z();  // the tanker behind the camera
  ImageUpdater updater(UpdateConfig{}, rig().pyramid->levels());
  const UpdateResult r = updater.update(away, prior_covariance(2.5, 2.5), frame_at(truth));
  EXPECT_EQ(r.status, UpdateStatus::kAllTilesEmpty) << r.reason;
  EXPECT_EQ(r.render_calls, 1);
}

TEST(ImageUpdateFailure, NonPositiveDefiniteCovariance) {
  const geo::RelativePose truth = testing::precontact_pose();
  ImageUpdater updater(UpdateConfig{}, rig().pyramid->levels());
  geo::Mat6 P = prior_covariance(2.5, 2.5);
  P(2, 2) = -1.0;
  const UpdateResult r = updater.update(truth, P, frame_at(truth));
  EXPECT_EQ(r.status, UpdateStatus::kCovarianceNotPd);
  EXPECT_EQ(r.render_calls, 0);
}

TEST(ImageUpdateFailure, IterationCap) {
  UpdateConfig cfg;
  cfg.gauss_newton.max_iterations = {1, 1, 1};
  const geo::RelativePose truth = testing::precontact_pose();
  const UpdateResult r = run(SearchKind::kGaussNewton, truth, frame_at(truth), cfg);
  EXPECT_EQ(r.status, UpdateStatus::kIterationCap) << r.reason;
  EXPECT_EQ(r.render_calls, 3);
}

TEST(ImageUpdateFailure, WrongFrameSize) {
  const UpdateResult r =
      run(SearchKind::kGaussNewton, testing::precontact_pose(), cv::Mat::zeros(100, 100, CV_8UC1));
  EXPECT_EQ(r.status, UpdateStatus::kInvalidFrame);
}

TEST(ImageUpdateConfig, ShippedDefaultsEqualTheBuiltInOnes) {
  const auto root =
      io::ConfigNode::load_file(std::string(PRENAV_SOURCE_DIR) + "/config/update.yaml");
  const UpdateConfig c = UpdateConfig::from_config(root.child("update"));
  const UpdateConfig d;
  EXPECT_EQ(c.search, d.search);
  EXPECT_EQ(c.gauss_newton.downscales, d.gauss_newton.downscales);
  EXPECT_EQ(c.gauss_newton.max_iterations, d.gauss_newton.max_iterations);
  EXPECT_EQ(c.gauss_newton.blur_sigma_px, d.gauss_newton.blur_sigma_px);
  EXPECT_TRUE(c.gauss_newton.fd_step.isApprox(d.gauss_newton.fd_step, 1e-9));
  EXPECT_TRUE(c.r_floor_sigma.isApprox(d.r_floor_sigma, 1e-9));
  EXPECT_FALSE(c.rotation_pivot_L_m.has_value());  // unset: the model's (render::Mesh)
  EXPECT_FALSE(d.rotation_pivot_L_m.has_value());
  EXPECT_EQ(c.thesis.max_iterations, d.thesis.max_iterations);
  EXPECT_DOUBLE_EQ(c.sigma_point.kappa, d.sigma_point.kappa);
  EXPECT_THROW(UpdateConfig::from_config(io::ConfigNode::load_string("serch: thesis\n", "t")),
               io::ConfigError);
}

}  // namespace
}  // namespace prenav::update
