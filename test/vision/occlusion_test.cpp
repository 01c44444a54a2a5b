// The occlusion check (vision/occlusion.hpp) on synthetic OpenCV-drawn images: a tanker-like
// silhouette (fuselage 140, engines 200 on a 0 sky, the model's IR levels) at 320x256.
#include <prenav/geo/units.hpp>
#include <prenav/io/config.hpp>
#include <prenav/vision/occlusion.hpp>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>

using prenav::geo::kPi;

namespace prenav::vision {
namespace {

cv::Mat tanker(int dx = 0) {
  cv::Mat img = cv::Mat::zeros(256, 320, CV_8UC1);
  cv::ellipse(img, cv::Point(160 + dx, 128), cv::Size(110, 18), 0, 0, 360, cv::Scalar(140),
              cv::FILLED);
  cv::rectangle(img, cv::Rect(60 + dx, 120, 200, 16), cv::Scalar(140), cv::FILLED);
  for (int x : {80, 110, 210, 240}) {
    cv::circle(img, cv::Point(x + dx, 140), 7, cv::Scalar(200), cv::FILLED);
  }
  return img;
}

TEST(Occlusion, ExactMatchUnderGainAndOffsetIsExplained) {
  const cv::Mat render = tanker();
  cv::Mat frame;
  render.convertTo(frame, CV_32F, 0.8, 20.0);
  const OcclusionConfig c;
  const UnexplainedRegion u = unexplained_region(frame, render, c, 1.0);
  EXPECT_EQ(u.area_px, 0);
  EXPECT_FALSE(occluded(u, c));
  // An exact affine relation is recovered to float round-off.
  EXPECT_NEAR(u.gain, 0.8, 1e-4);
  EXPECT_NEAR(u.offset, 20.0, 1e-2);
  EXPECT_GT(u.silhouette_px, 5000);
}

TEST(Occlusion, MisregistrationOfTwoPixelsIsAnEdgeBandAndExplained) {
  // A 2 px shift leaves bands 2 px wide (3 with the 1 px blur) along the vertical edges:
  // narrower than the 5 px opening.
  const OcclusionConfig c;
  for (int dx : {1, 2}) {
    const UnexplainedRegion u = unexplained_region(tanker(dx), tanker(), c, 1.0);
    EXPECT_EQ(u.area_px, 0) << "shift " << dx;
  }
}

TEST(Occlusion, SensorNoiseIsExplained) {
  // 5% noise (sigma 12.75 levels) blurred by a 1 px Gaussian has sigma 12.75 / (2 sqrt(pi))
  // = 3.6 levels: the 30-level threshold is 8 sigma away.
  cv::Mat frame;
  tanker().convertTo(frame, CV_32F);
  cv::Mat noise(frame.size(), CV_32F);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 12.75);
  frame += noise;
  const UnexplainedRegion u = unexplained_region(frame, tanker(), OcclusionConfig{}, 1.0);
  EXPECT_EQ(u.area_px, 0);
}

TEST(Occlusion, GlareDiscOverTheFuselageIsUnexplained) {
  cv::Mat frame = tanker();
  const int r = 30;
  cv::circle(frame, cv::Point(150, 125), r, cv::Scalar(255), cv::FILLED);
  const OcclusionConfig c;
  const UnexplainedRegion u = unexplained_region(frame, tanker(), c, 1.0);
  // The disc differs from the render by 115 (fuselage) to 255 (sky) levels everywhere, far
  // above the threshold; the blur moves its edge by under a pixel and the opening keeps a
  // disc, so the area is pi r^2 to within the ring of one pixel: 2 pi r / (pi r^2) = 7%.
  const double disc = kPi * r * r;
  EXPECT_NEAR(u.area_px, disc, 0.07 * disc);
  EXPECT_TRUE(occluded(u, c));
  EXPECT_TRUE(u.bounds.contains(cv::Point(150, 125)));
}

TEST(Occlusion, DarkBoomAcrossTheViewIsUnexplained) {
  cv::Mat frame = tanker();
  const int w = 20;
  cv::line(frame, cv::Point(170, 0), cv::Point(150, 255), cv::Scalar(40), w);
  const OcclusionConfig c;
  const UnexplainedRegion u = unexplained_region(frame, tanker(), c, 1.0);
  // Level 40 against the sky (0) and the fuselage (140, 200): 40 to 160 levels off, above
  // the threshold along the whole bar, about w x 256 px (the bar's slant adds 0.3%, its
  // round caps and the blurred edges a ring of a pixel on each side: 2/w = 10%).
  const double bar = w * 256.0;
  EXPECT_NEAR(u.area_px, bar, 0.10 * bar);
  EXPECT_TRUE(occluded(u, c));
}

TEST(Occlusion, SpecksNarrowerThanTheOpeningAreIgnored) {
  // A saturated streak 1 px wide, blurred by 1 px: 255 [Phi(x + 1/2) - Phi(x - 1/2)] is 61
  // levels at x = 1 and 15 at x = 2, so 3 px exceed the 30-level threshold, fewer than the
  // 5 px opening; a 2x2 speck is narrower still.
  cv::Mat frame = tanker();
  cv::rectangle(frame, cv::Rect(20, 20, 2, 2), cv::Scalar(255), cv::FILLED);
  cv::rectangle(frame, cv::Rect(280, 200, 1, 40), cv::Scalar(255), cv::FILLED);
  const UnexplainedRegion u = unexplained_region(frame, tanker(), OcclusionConfig{}, 1.0);
  EXPECT_EQ(u.area_px, 0);
}

TEST(Occlusion, EmptyRenderIsUnexplainedEverywhere) {
  const cv::Mat sky = cv::Mat::zeros(256, 320, CV_8UC1);
  const UnexplainedRegion u = unexplained_region(tanker(), sky, OcclusionConfig{}, 1.0);
  EXPECT_TRUE(std::isinf(u.fraction));
  EXPECT_TRUE(occluded(u, OcclusionConfig{}));
}

TEST(Occlusion, DisabledCheckNeverRefuses) {
  cv::Mat frame = tanker();
  cv::circle(frame, cv::Point(150, 125), 40, cv::Scalar(255), cv::FILLED);
  OcclusionConfig c;
  c.enabled = false;
  EXPECT_FALSE(occluded(unexplained_region(frame, tanker(), c, 1.0), c));
}

TEST(Occlusion, DownscaleNarrowsTheOpening) {
  // At downscale 2 a 5 px (full-resolution) opening is 3 px: a 4 px wide strip survives it,
  // at downscale 1 it does not.
  cv::Mat frame = tanker();
  cv::rectangle(frame, cv::Rect(280, 160, 4, 60), cv::Scalar(255), cv::FILLED);
  const OcclusionConfig c;
  EXPECT_EQ(unexplained_region(frame, tanker(), c, 0.0, 1).area_px, 0);
  EXPECT_GT(unexplained_region(frame, tanker(), c, 0.0, 2).area_px, 0);
}

TEST(Occlusion, SizeMismatchIsMisuse) {
  EXPECT_THROW(
      unexplained_region(tanker(), cv::Mat::zeros(10, 10, CV_8UC1), OcclusionConfig{}, 1.0),
      std::invalid_argument);
}

TEST(Occlusion, ConfigIsValidated) {
  const auto load = [](const std::string& t) {
    return OcclusionConfig::from_config(io::ConfigNode::load_string(t, "o.yaml"));
  };
  const OcclusionConfig c = load("enabled: false\nresidual_level: 50\nmin_width_px: 7\n");
  EXPECT_FALSE(c.enabled);
  EXPECT_DOUBLE_EQ(c.residual_level, 50.0);
  EXPECT_EQ(c.min_width_px, 7);
  EXPECT_THROW(load("min_width_px: 2.5\n"), io::ConfigError);
  EXPECT_THROW(load("max_fraction: 2\n"), io::ConfigError);
  EXPECT_THROW(load("residual_levl: 3\n"), io::ConfigError);
}

}  // namespace
}  // namespace prenav::vision
