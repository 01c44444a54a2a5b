// Camera intrinsics from config, and the downscale's pixel-centre mapping.
#include <prenav/io/config.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/render/camera.hpp>

#include <gtest/gtest.h>

namespace prenav::render {
namespace {

TEST(Camera, FromConfig) {
  const auto node = io::ConfigNode::load_string(
      "fx_px: 700\nfy_px: 701\ncx_px: 319.5\ncy_px: 255.5\nwidth_px: 640\nheight_px: 512\n",
      "cam.yaml");
  const CameraIntrinsics c = CameraIntrinsics::from_config(node);
  EXPECT_EQ(c.fx, 700.0);
  EXPECT_EQ(c.fy, 701.0);
  EXPECT_EQ(c.cx, 319.5);
  EXPECT_EQ(c.cy, 255.5);
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.height, 512);
  // OpenCV projection
  const Eigen::Vector2d uv = c.project(Eigen::Vector3d(1.0, -2.0, 10.0));
  EXPECT_DOUBLE_EQ(uv.x(), 700.0 * 0.1 + 319.5);
  EXPECT_DOUBLE_EQ(uv.y(), 701.0 * -0.2 + 255.5);
}

TEST(Camera, ConfigErrorsNameTheKey) {
  const auto bad = io::ConfigNode::load_string(
      "fx_px: -700\nfy_px: 701\ncx_px: 319.5\ncy_px: 255.5\nwidth_px: 640\nheight_px: 512\n",
      "cam.yaml");
  try {
    CameraIntrinsics::from_config(bad);
    FAIL() << "negative focal length accepted";
  } catch (const io::ConfigError& e) {
    EXPECT_EQ(e.key(), "fx_px");
  }
  const auto typo = io::ConfigNode::load_string(
      "fx_px: 700\nfy_px: 701\ncx_px: 319.5\ncy_px: 255.5\nwidth_px: 640\nheight_px: 512\n"
      "widht_px: 3\n",
      "cam.yaml");
  EXPECT_THROW(CameraIntrinsics::from_config(typo), io::ConfigError);
}

// A pixel of the 1/f image covers f x f pixels: the centre u' of small pixel i' is the mean of
// the big pixels f i' .. f i' + f - 1, so a point projecting to u projects to (u + 0.5)/f - 0.5.
TEST(Camera, DownscaleKeepsPixelCentres) {
  CameraIntrinsics c{700.0, 700.0, 319.5, 255.5, 640, 512};
  const CameraIntrinsics h = c.downscaled(4);
  EXPECT_EQ(h.width, 160);
  EXPECT_EQ(h.height, 128);
  const Eigen::Vector3d p(1.3, -0.7, 25.0);
  EXPECT_NEAR(h.project(p).x(), (c.project(p).x() + 0.5) / 4 - 0.5, 1e-12);
  EXPECT_NEAR(h.project(p).y(), (c.project(p).y() + 0.5) / 4 - 0.5, 1e-12);
  EXPECT_THROW(c.downscaled(0), std::invalid_argument);
}

TEST(Camera, ShippedCameraConfigLoads) {
  const auto node =
      io::ConfigNode::load_file(std::string(PRENAV_SOURCE_DIR) + "/config/camera.yaml");
  const RendererConfig r = RendererConfig::from_config(node);
  EXPECT_GT(r.camera.width, 0);
  EXPECT_LT(r.near_m, 3.0);  // covers 3-300 m
  EXPECT_GT(r.far_m, 300.0);
}

}  // namespace
}  // namespace prenav::render
