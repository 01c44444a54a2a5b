// config/navigator.yaml, the documented navigator example, is the main job's navigator: read
// as flight software reads it (nav::read_navigator_config), it gives the filter, the camera
// and the image update that the simulator builds from precontact_nav_realistic.yaml.
#include <prenav/io/data_paths.hpp>
#include <prenav/nav/navigator.hpp>
#include <prenav/sim/scenario.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace prenav::nav {
namespace {

TEST(NavigatorConfigExample, IsTheMainJobsNavigator) {
  const std::string dir = std::string(PRENAV_SOURCE_DIR) + "/config";
  const NavigatorConfig a = read_navigator_config(dir + "/navigator.yaml", io::config_dirs());
  const NavigatorConfig b = sim::navigator_config(
      sim::read_scenario(dir + "/scenarios/precontact_nav_realistic.yaml", io::config_dirs()));
  // Same numbers read from the same decimal text: equal exactly.
  EXPECT_EQ(a.filter.initial_covariance(), b.filter.initial_covariance());
  EXPECT_EQ(a.filter.noise_psd(), b.filter.noise_psd());
  EXPECT_EQ(a.filter.consider.covariance(), b.filter.consider.covariance());
  EXPECT_EQ(a.filter.camera.p_c_W_m, b.filter.camera.p_c_W_m);
  EXPECT_EQ(a.filter.camera.C_W_c, b.filter.camera.C_W_c);
  EXPECT_EQ(a.filter.filter_rate_hz, b.filter.filter_rate_hz);
  EXPECT_EQ(a.filter.imu.sample_interval_s, b.filter.imu.sample_interval_s);
  ASSERT_TRUE(a.has_image);
  EXPECT_EQ(std::filesystem::canonical(a.image.model_path),
            std::filesystem::canonical(b.image.model_path));
  const render::CameraIntrinsics& ca = a.image.renderer.camera;
  const render::CameraIntrinsics& cb = b.image.renderer.camera;
  EXPECT_EQ(ca.width, cb.width);
  EXPECT_EQ(ca.height, cb.height);
  EXPECT_EQ(ca.fx, cb.fx);
  EXPECT_EQ(ca.cy, cb.cy);
  EXPECT_EQ(ca.distortion_coefficients, cb.distortion_coefficients);
  EXPECT_EQ(a.image.update.search, b.image.update.search);
  EXPECT_EQ(a.mode, WorkerMode::kThread);  // what flight software runs
}

}  // namespace
}  // namespace prenav::nav
