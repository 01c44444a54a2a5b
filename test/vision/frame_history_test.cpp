// Stale-frame detection (vision/frame_history.hpp).
#include <prenav/vision/frame_history.hpp>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace prenav::vision {
namespace {

cv::Mat noisy_frame(int seed) {
  cv::Mat m(256, 320, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

TEST(FrameHistory, NewFramesAreNotRepeats) {
  FrameHistory h(10.0);
  for (int k = 0; k < 20; ++k) EXPECT_FALSE(h.repeated(noisy_frame(k), 0.5 * k)) << k;
}

TEST(FrameHistory, TheSameFrameAgainInsideTheWindowIsARepeat) {
  FrameHistory h(10.0);
  const cv::Mat a = noisy_frame(1);
  EXPECT_FALSE(h.repeated(a, 0.0));
  EXPECT_FALSE(h.repeated(noisy_frame(2), 1.0));
  EXPECT_TRUE(h.repeated(a.clone(), 3.0));  // a copy: content, not identity
}

TEST(FrameHistory, OnePixelMakesADifferentFrame) {
  FrameHistory h(10.0);
  cv::Mat a = noisy_frame(1);
  EXPECT_FALSE(h.repeated(a, 0.0));
  cv::Mat b = a.clone();
  b.at<unsigned char>(100, 100) ^= 1;
  EXPECT_FALSE(h.repeated(b, 1.0));
}

TEST(FrameHistory, FramesOlderThanTheWindowAreForgotten) {
  FrameHistory h(5.0);
  const cv::Mat a = noisy_frame(1);
  EXPECT_FALSE(h.repeated(a, 0.0));
  for (int k = 1; k <= 5; ++k) EXPECT_FALSE(h.repeated(noisy_frame(10 + k), k));
  EXPECT_FALSE(h.repeated(a, 5.0));  // t = 0 is outside (0, 5]
  EXPECT_LE(h.size(), 6u);
}

TEST(FrameHistory, ZeroWindowDisablesTheCheck) {
  FrameHistory h(0.0);
  const cv::Mat a = noisy_frame(1);
  EXPECT_FALSE(h.repeated(a, 0.0));
  EXPECT_FALSE(h.repeated(a, 1.0));
  EXPECT_EQ(h.size(), 0u);
}

TEST(FrameHistory, HashDependsOnContentNotLayout) {
  // A view into a larger image (rows not contiguous) hashes like its compact copy; the same
  // bytes as another size or type do not.
  const cv::Mat big = noisy_frame(3);
  const cv::Mat view = big(cv::Rect(10, 10, 100, 50));
  ASSERT_FALSE(view.isContinuous());
  EXPECT_EQ(frame_hash(view), frame_hash(view.clone()));
  const cv::Mat flat = big.reshape(1, 128);
  EXPECT_NE(frame_hash(flat), frame_hash(big));
}

}  // namespace
}  // namespace prenav::vision
