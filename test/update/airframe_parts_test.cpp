// The direct search's airframe-part terms (issue 20 s.2) on the shared tanker rig, same-model
// frames as the fixture, each changed in the one way the term is for:
// - the wing's bend fitted as a parameter (DirectConfig::wing_bend): the frame drawn from the
//   model with its wings bent beyond the model's bend;
// - the part separation (DirectConfig::part_separation): the frame drawn from the model with
//   one side of the airframe (every vertex beyond the left wing's root, y_L < -2 m: the left
//   wing, its engines and the left tailplane) displaced - a part that is not where the model
//   has it.
#include <prenav/geo/units.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/render/model.hpp>
#include <prenav/update/image_update.hpp>

#include <gtest/gtest.h>

#include "update/test_poses.hpp"
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <vector>

using prenav::geo::kDegToRad;

namespace prenav::update {
namespace {

testing::TankerRig& rig() { return testing::tanker_rig(); }

UpdateConfig direct_config(bool parts, bool bend) {
  UpdateConfig cfg;
  cfg.search = SearchKind::kDirect;
  cfg.direct.part_separation = parts;
  cfg.direct.wing_bend = bend;
  return cfg;
}

// The rig's frame at `truth`, drawn from its model changed by `change`.
cv::Mat frame_of_changed_model(const geo::RelativePose& truth,
                               const std::function<void(render::Mesh&)>& change) {
  render::Mesh mesh = rig().mesh;
  change(mesh);
  render::RendererConfig config;
  config.camera = testing::test_camera();
  config.near_m = 1.0;
  config.far_m = 500.0;
  RendererPyramid pyramid(config, mesh, {1});
  return pyramid.levels()[0]->render({truth})[0].clone();
}

cv::Mat frame_with_left_side_moved(const geo::RelativePose& truth, const Eigen::Vector3f& d_L) {
  return frame_of_changed_model(truth, [&](render::Mesh& m) {
    for (Eigen::Vector3f& p : m.positions_L) {
      if (p.y() < -2.0f) p += d_L;
    }
  });
}

// A tracking update from a few centimetres and hundredths of a degree off (the filter's steady
// state order).
UpdateResult track(const cv::Mat& frame, const geo::RelativePose& truth, bool parts, bool bend) {
  ImageUpdater updater(direct_config(parts, bend), rig().pyramid->levels());
  geo::Vec6 d;
  d << 0.04, -0.03, 0.05, 0.05 * kDegToRad, -0.04 * kDegToRad, 0.06 * kDegToRad;
  return updater.update(truth.boxplus(d), testing::diagonal_pose_covariance(0.05, 0.06), frame);
}

double position_error_m(const UpdateResult& r, const geo::RelativePose& truth) {
  return r.measurement.pose.boxminus(truth).head<3>().norm();
}

class PartsAt : public ::testing::TestWithParam<int> {
 protected:
  geo::RelativePose truth() const {
    return GetParam() == 0 ? testing::precontact_pose() : testing::contact_pose();
  }
};

// The model's own wings: the bend fitted is the rasterisation's noise, and the pose is as good
// as without the parameter. Bent 0.3 m further at the tips (a fuel load's difference, the truth
// pipeline's wing_tip_deflection_sigma_m): the fit finds the bend and the pose stays within
// 4 sigma of its R (the 6-axis check of direct_search_test), where without the parameter the
// bend pulls the pose off by many sigmas (the case the parameter is for: were it not so, this
// test would not show anything).
TEST_P(PartsAt, TheWingsBendIsFittedNotTakenForAPoseError) {
  const cv::Mat clean = testing::tanker_frame(truth());
  const UpdateResult c = track(clean, truth(), false, true);
  ASSERT_TRUE(c.ok()) << status_name(c.status) << " " << c.reason;
  // 2 cm: the same-model fit's tracking error is millimetres; the bend's column is a
  // translation's over the outer wing, so its noise is of the same order in metres.
  EXPECT_LT(std::abs(c.wing_bend_m), 0.02);
  const cv::Mat bent =
      frame_of_changed_model(truth(), [](render::Mesh& m) { render::bend_wings(m, 0.3); });
  const UpdateResult on = track(bent, truth(), false, true);
  const UpdateResult off = track(bent, truth(), false, false);
  ASSERT_TRUE(on.ok()) << status_name(on.status) << " " << on.reason;
  // The bend found with its sign and at least half its size, not more than half again: the
  // column is the image's linear response, and 0.3 m at the tip moves its edge by about
  // 3 px at pre-contact (f 343 px, 30 m), beyond the linear reach of a 1 px blur, so the fit
  // under-reads it there (0.22 m measured; the pose is what must stay right, below).
  EXPECT_GT(on.wing_bend_m, 0.15);
  EXPECT_LT(on.wing_bend_m, 0.45);
  std::printf("bend: fitted %.3f m on the bent frame, %.4f m on the clean one\n", on.wing_bend_m,
              c.wing_bend_m);
  const geo::Vec6 e = on.measurement.pose.boxminus(truth());
  for (int k = 0; k < 6; ++k) {
    EXPECT_LE(std::abs(e(k)), 4.0 * std::sqrt(on.measurement.R(k, k))) << "axis " << k;
  }
  if (off.ok()) {
    const geo::Vec6 e_off = off.measurement.pose.boxminus(truth());
    EXPECT_GT(e_off.dot(off.measurement.R.ldlt().solve(e_off)), 100.0)
        << "the bend does not pull a fit without the parameter: this test shows nothing";
  }
}

// The clean frame: every part tested, none excluded, and the measurement exactly the one
// without the separation.
TEST_P(PartsAt, ACleanFrameExcludesNoPart) {
  const cv::Mat frame = testing::tanker_frame(truth());
  const UpdateResult on = track(frame, truth(), true, true);
  const UpdateResult off = track(frame, truth(), false, true);
  ASSERT_TRUE(on.ok()) << status_name(on.status) << " " << on.reason;
  ASSERT_TRUE(off.ok());
  EXPECT_EQ(on.parts_tested, 4);
  EXPECT_EQ(on.excluded_part, -1);
  EXPECT_EQ(on.measurement.pose.s_c, off.measurement.pose.s_c);
  EXPECT_EQ(on.measurement.pose.C_L_c, off.measurement.pose.C_L_c);
}

// The left side 0.6 m forward pulls the whole fit off by decimetres; the separation finds
// that side (part 2), and the fit without it is at least twice as close (it is fitted on
// parts drawn where the model has them; what remains is the displaced side's drawing over
// them). 1.2 m: no measurement is accepted that is not at least as good - the update fails
// (the parts disagree, or the render leaves the displaced wing unexplained) or excludes it.
TEST_P(PartsAt, ADisplacedPartIsExcludedOrTheUpdateRefused) {
  {
    const cv::Mat frame = frame_with_left_side_moved(truth(), Eigen::Vector3f(0.6f, 0.0f, 0.0f));
    const UpdateResult on = track(frame, truth(), true, true);
    const UpdateResult off = track(frame, truth(), false, true);
    ASSERT_TRUE(off.ok()) << status_name(off.status) << " " << off.reason;
    ASSERT_TRUE(on.ok()) << status_name(on.status) << " " << on.reason;
    EXPECT_EQ(on.excluded_part, 2);
    EXPECT_LT(position_error_m(on, truth()), 0.5 * position_error_m(off, truth()));
  }
  {
    const cv::Mat frame = frame_with_left_side_moved(truth(), Eigen::Vector3f(1.2f, 0.0f, 0.0f));
    const UpdateResult on = track(frame, truth(), true, true);
    const UpdateResult off = track(frame, truth(), false, true);
    ASSERT_TRUE(off.ok()) << status_name(off.status) << " " << off.reason;
    if (on.ok()) {
      EXPECT_EQ(on.excluded_part, 2);
      EXPECT_LT(position_error_m(on, truth()), 0.5 * position_error_m(off, truth()));
    } else {
      EXPECT_TRUE(on.status == UpdateStatus::kPartsDisagree || on.status == UpdateStatus::kOccluded)
          << status_name(on.status) << " " << on.reason;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Positions, PartsAt, ::testing::Values(0, 1),
                         [](const ::testing::TestParamInfo<int>& i) {
                           return i.param == 0 ? std::string("Precontact") : std::string("Contact");
                         });

}  // namespace
}  // namespace prenav::update
