#include <prenav/vision/undistort.hpp>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <vector>

namespace prenav::vision {

namespace {

cv::Matx33d K_of(const render::CameraIntrinsics& c) {
  return {c.fx, 0.0, c.cx, 0.0, c.fy, c.cy, 0.0, 0.0, 1.0};
}

cv::Mat D_of(const render::CameraIntrinsics& c) {
  cv::Mat d(1, 4, CV_64F);
  for (int k = 0; k < 4; ++k)
    d.at<double>(0, k) = c.distortion_coefficients[static_cast<std::size_t>(k)];
  return d;
}

}  // namespace

Undistorter::Undistorter(const render::CameraIntrinsics& camera) {
  if (!camera.distorted()) return;
  const cv::Size size(camera.width, camera.height);
  const cv::Matx33d K = K_of(camera);
  if (camera.distortion == render::DistortionModel::kEquidistant) {
    cv::fisheye::initUndistortRectifyMap(K, D_of(camera), cv::Matx33d::eye(), K, size, CV_16SC2,
                                         map1_, map2_);
  } else {
    cv::initUndistortRectifyMap(K, D_of(camera), cv::Matx33d::eye(), K, size, CV_16SC2, map1_,
                                map2_);
  }
}

const cv::Mat& Undistorter::apply(const cv::Mat& frame) {
  if (!active()) {
    passthrough_ = frame;
    return passthrough_;
  }
  cv::remap(frame, out_, map1_, map2_, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  return out_;
}

cv::Mat distorted_positions(const render::CameraIntrinsics& camera) {
  const cv::Size size(camera.width, camera.height);
  cv::Mat m1, m2;
  const cv::Matx33d K = K_of(camera);
  if (camera.distortion == render::DistortionModel::kEquidistant) {
    // OpenCV's fisheye maps come as separate x and y planes (it refuses CV_32FC2).
    cv::fisheye::initUndistortRectifyMap(K, D_of(camera), cv::Matx33d::eye(), K, size, CV_32F, m1,
                                         m2);
    cv::Mat xy;
    cv::merge(std::vector<cv::Mat>{m1, m2}, xy);
    return xy;
  } else {
    cv::initUndistortRectifyMap(K, D_of(camera), cv::Matx33d::eye(), K, size, CV_32FC2, m1, m2);
  }
  return m1;
}

std::vector<cv::Point2d> normalised_rays(const render::CameraIntrinsics& camera,
                                         const std::vector<cv::Point2d>& px) {
  std::vector<cv::Point2d> n;
  if (!camera.distorted()) {
    n.reserve(px.size());
    for (const cv::Point2d& p : px) {
      n.emplace_back((p.x - camera.cx) / camera.fx, (p.y - camera.cy) / camera.fy);
    }
    return n;
  }
  const cv::TermCriteria converged(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-12);
  if (camera.distortion == render::DistortionModel::kEquidistant) {
    cv::fisheye::undistortPoints(px, n, K_of(camera), D_of(camera), cv::noArray(), cv::noArray(),
                                 converged);
  } else {
    cv::undistortPoints(px, n, K_of(camera), D_of(camera), cv::noArray(), cv::noArray(), converged);
  }
  return n;
}

cv::Mat pinhole_positions(const render::CameraIntrinsics& camera) {
  std::vector<cv::Point2d> px;
  px.reserve(static_cast<std::size_t>(camera.width) * static_cast<std::size_t>(camera.height));
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) px.emplace_back(u, v);
  }
  const std::vector<cv::Point2d> n = normalised_rays(camera, px);
  cv::Mat out(camera.height, camera.width, CV_32FC2);
  for (std::size_t i = 0; i < n.size(); ++i) {
    out.at<cv::Point2f>(static_cast<int>(i) / camera.width, static_cast<int>(i) % camera.width) =
        cv::Point2f(static_cast<float>(camera.fx * n[i].x + camera.cx),
                    static_cast<float>(camera.fy * n[i].y + camera.cy));
  }
  return out;
}

}  // namespace prenav::vision
