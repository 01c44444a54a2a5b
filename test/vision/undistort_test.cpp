// The lens maps of vision/undistort.hpp: the pinhole image's pixels to the distorted frame
// and back, and the undistortion of a frame drawn through the lens.
#include <prenav/render/camera.hpp>
#include <prenav/vision/undistort.hpp>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>

namespace prenav::vision {
namespace {

render::CameraIntrinsics lens_camera(render::DistortionModel model) {
  render::CameraIntrinsics c{343.1, 343.1, 159.5, 127.5, 320, 256};
  c.distortion = model;
  c.distortion_coefficients = model == render::DistortionModel::kRadTan
                                  ? std::array<double, 4>{-0.08, 0.01, 0.0005, -0.0003}
                                  : std::array<double, 4>{0.02, -0.01, 0.0, 0.0};
  return c;
}

// pinhole_positions inverts distorted_positions: a pinhole pixel taken to the distorted frame,
// then back through pinhole_positions (sampled bilinearly there, as cv::remap does) returns
// to itself. The bilinear sampling of a smooth map errs by about its second derivative / 8:
// the lens's is under 0.01 px per px^2 here (measured round trip 0.0006 px), so 0.01 px.
TEST(Undistort, PinholePositionsInvertDistortedPositions) {
  for (auto model : {render::DistortionModel::kRadTan, render::DistortionModel::kEquidistant}) {
    const render::CameraIntrinsics c = lens_camera(model);
    const cv::Mat to_distorted = distorted_positions(c);
    const cv::Mat to_pinhole = pinhole_positions(c);
    ASSERT_EQ(to_pinhole.size(), cv::Size(320, 256));
    ASSERT_EQ(to_pinhole.type(), CV_32FC2);
    double worst = 0.0;
    double moved = 0.0;
    int checked = 0;
    for (int v = 8; v < 248; v += 8) {
      for (int u = 8; u < 312; u += 8) {
        const cv::Point2f d = to_distorted.at<cv::Point2f>(v, u);
        moved = std::max(moved, static_cast<double>(std::hypot(d.x - u, d.y - v)));
        if (d.x < 0 || d.y < 0 || d.x >= 319 || d.y >= 255) continue;
        const int x0 = static_cast<int>(d.x), y0 = static_cast<int>(d.y);
        const float fx = d.x - x0, fy = d.y - y0;
        const cv::Point2f back = to_pinhole.at<cv::Point2f>(y0, x0) * (1 - fx) * (1 - fy) +
                                 to_pinhole.at<cv::Point2f>(y0, x0 + 1) * fx * (1 - fy) +
                                 to_pinhole.at<cv::Point2f>(y0 + 1, x0) * (1 - fx) * fy +
                                 to_pinhole.at<cv::Point2f>(y0 + 1, x0 + 1) * fx * fy;
        worst = std::max(worst, static_cast<double>(std::hypot(back.x - u, back.y - v)));
        ++checked;
      }
    }
    EXPECT_LT(worst, 0.01) << "model " << static_cast<int>(model);
    EXPECT_GT(checked, 900);
    EXPECT_GT(moved, 1.0) << "the lens must move pixels (else the test proves nothing)";
  }
}

// The lens model itself, against the formulas written out here (issue 16: k1 halved in the
// coefficients OpenCV is handed survived every other test, the round trip above included,
// since both directions use the same coefficients). Radial-tangential (Kalibr/EuRoC "radtan"):
// x_d = x (1 + k1 r^2 + k2 r^4) + 2 p1 x y + p2 (r^2 + 2 x^2), y_d likewise; equidistant:
// theta = atan(r), theta_d = theta (1 + k1 theta^2 + k2 theta^4 + ...), x_d = x theta_d / r.
// OpenCV's maps are single precision: 1e-3 px.
TEST(Undistort, DistortedPositionsFollowTheLensFormulas) {
  for (auto model : {render::DistortionModel::kRadTan, render::DistortionModel::kEquidistant}) {
    const render::CameraIntrinsics c = lens_camera(model);
    const cv::Mat to_distorted = distorted_positions(c);
    const auto& k = c.distortion_coefficients;
    double worst = 0.0;
    for (int v = 0; v < 256; v += 17) {
      for (int u = 0; u < 320; u += 19) {
        const double x = (u - c.cx) / c.fx, y = (v - c.cy) / c.fy, r2 = x * x + y * y;
        double xd = x, yd = y;
        if (model == render::DistortionModel::kRadTan) {
          const double radial = 1.0 + k[0] * r2 + k[1] * r2 * r2;
          xd = x * radial + 2.0 * k[2] * x * y + k[3] * (r2 + 2.0 * x * x);
          yd = y * radial + k[2] * (r2 + 2.0 * y * y) + 2.0 * k[3] * x * y;
        } else if (r2 > 0.0) {
          const double r = std::sqrt(r2), th = std::atan(r), t2 = th * th;
          const double thd = th * (1.0 + k[0] * t2 + k[1] * t2 * t2 + k[2] * t2 * t2 * t2 +
                                   k[3] * t2 * t2 * t2 * t2);
          xd = x * thd / r;
          yd = y * thd / r;
        }
        const cv::Point2f d = to_distorted.at<cv::Point2f>(v, u);
        worst = std::max(worst, std::hypot(d.x - (c.fx * xd + c.cx), d.y - (c.fy * yd + c.cy)));
      }
    }
    EXPECT_LT(worst, 1e-3) << "model " << static_cast<int>(model);
  }
}

}  // namespace
}  // namespace prenav::vision
