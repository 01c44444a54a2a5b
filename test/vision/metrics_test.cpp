// Metrics of section 2.8 on synthetic OpenCV-drawn images (no renderer needed).
#include <prenav/io/config.hpp>
#include <prenav/vision/metrics.hpp>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>

namespace prenav::vision {
namespace {

cv::Mat rectangle_image(int dx = 0, double value = 200.0) {
  cv::Mat img = cv::Mat::zeros(64, 80, CV_8UC1);
  cv::rectangle(img, cv::Rect(20 + dx, 16, 30, 24), cv::Scalar(value), cv::FILLED);
  return img;
}

TEST(Metrics, NormalisationGivesZeroMeanUnitVariance) {
  cv::Mat f = to_gray_float(rectangle_image());
  ASSERT_TRUE(normalize_in_place(f, 1e-6));
  cv::Scalar mean, sd;
  cv::meanStdDev(f, mean, sd);
  EXPECT_NEAR(mean[0], 0.0, 1e-5);  // float accumulation over 5120 pixels
  EXPECT_NEAR(sd[0], 1.0, 1e-5);
}

TEST(Metrics, ConstantImageIsEmptyAndScoresInfinity) {
  const cv::Mat flat(64, 80, CV_8UC1, cv::Scalar(90));
  MetricConfig m;
  EXPECT_TRUE(make_feature(flat, m).empty);
  const FeatureImage ref = make_feature(rectangle_image(), m);
  const std::vector<double> s = score_tiles({flat, rectangle_image()}, ref, m);
  EXPECT_TRUE(std::isinf(s[0]));
  EXPECT_NEAR(s[1], 0.0, 1e-6);
}

TEST(Metrics, BrightnessAndOffsetDoNotChangeTheScore) {
  // (2.37) removes gain and offset: 100 + 0.5 I matches I exactly.
  MetricConfig m;
  cv::Mat a = to_gray_float(rectangle_image());
  cv::Mat b = 100.0f + 0.5f * a;
  EXPECT_NEAR(sum_squared_difference(make_feature(a, m).data, make_feature(b, m).data), 0.0, 1e-4);
}

TEST(Metrics, SsdGrowsWithMisalignment) {
  for (Metric metric : {Metric::kSsd, Metric::kGradient, Metric::kGradientThreshold}) {
    MetricConfig m;
    m.metric = metric;
    const FeatureImage ref = make_feature(rectangle_image(), m);
    std::vector<cv::Mat> tiles;
    for (int dx = 0; dx <= 3; ++dx) tiles.push_back(rectangle_image(dx));
    const std::vector<double> s = score_tiles(tiles, ref, m);
    EXPECT_NEAR(s[0], 0.0, 1e-6) << metric_name(metric);
    for (int k = 1; k < 4; ++k) EXPECT_GT(s[k], s[k - 1]) << metric_name(metric) << " " << k;
  }
}

TEST(Metrics, PrewittMagnitudeOfAStepEdge) {
  // A vertical step of height d: Gx = 3 d on both columns beside it (2.39), Gy = 0, so
  // (2.40) gives 9 d^2 there and 0 away from it.
  cv::Mat img = cv::Mat::zeros(10, 10, CV_32F);
  img(cv::Rect(5, 0, 5, 10)).setTo(2.0f);
  const cv::Mat g = prewitt_magnitude(img);
  EXPECT_FLOAT_EQ(g.at<float>(5, 4), 36.0f);
  EXPECT_FLOAT_EQ(g.at<float>(5, 5), 36.0f);
  EXPECT_FLOAT_EQ(g.at<float>(5, 2), 0.0f);
  EXPECT_FLOAT_EQ(g.at<float>(5, 7), 0.0f);
}

TEST(Metrics, GradientIsNormalisedAndThresholdIsBinary) {
  MetricConfig m;
  m.metric = Metric::kGradient;
  const FeatureImage g = make_feature(rectangle_image(), m);
  cv::Scalar mean, sd;
  cv::meanStdDev(g.data, mean, sd);
  EXPECT_NEAR(mean[0], 0.0, 1e-5);  // (2.41)
  EXPECT_NEAR(sd[0], 1.0, 1e-5);
  m.metric = Metric::kGradientThreshold;
  const FeatureImage t = make_feature(rectangle_image(), m);
  int ones = 0;
  for (int r = 0; r < t.data.rows; ++r) {
    for (int c = 0; c < t.data.cols; ++c) {
      const float v = t.data.at<float>(r, c);
      ASSERT_TRUE(v == 0.0f || v == 1.0f);
      ones += v == 1.0f;
    }
  }
  // The rectangle's outline: about 2 x (30 + 24) edge pixels, a few wide after the blur.
  EXPECT_GT(ones, 100);
  EXPECT_LT(ones, 1000);
}

TEST(Metrics, ParallelScoresEqualSerialOnes) {
  MetricConfig m;
  const FeatureImage ref = make_feature(rectangle_image(), m);
  std::vector<cv::Mat> tiles;
  for (int dx = -6; dx <= 6; ++dx) tiles.push_back(rectangle_image(dx));
  const std::vector<double> s = score_tiles(tiles, ref, m);
  for (std::size_t k = 0; k < tiles.size(); ++k) {
    EXPECT_DOUBLE_EQ(s[k], sum_squared_difference(make_feature(tiles[k], m).data, ref.data));
  }
}

TEST(Metrics, ColourFramesAreConvertedToGray) {
  cv::Mat bgr;
  cv::cvtColor(rectangle_image(), bgr, cv::COLOR_GRAY2BGR);
  const cv::Mat g = to_gray_float(bgr);
  EXPECT_EQ(g.type(), CV_32FC1);
  EXPECT_FLOAT_EQ(g.at<float>(20, 30), 200.0f);
}

TEST(Metrics, ConfigRejectsUnknownKeysAndMetrics) {
  const auto ok = io::ConfigNode::load_string("metric: gradient\nblur_sigma_px: 1.5\n", "t");
  const MetricConfig m = MetricConfig::from_config(ok);
  EXPECT_EQ(m.metric, Metric::kGradient);
  EXPECT_DOUBLE_EQ(m.blur_sigma_px, 1.5);
  EXPECT_THROW(MetricConfig::from_config(io::ConfigNode::load_string("blur_sigma: 1\n", "t")),
               io::ConfigError);
  EXPECT_THROW(MetricConfig::from_config(io::ConfigNode::load_string("metric: ncc\n", "t")),
               io::ConfigError);
}

}  // namespace
}  // namespace prenav::vision
