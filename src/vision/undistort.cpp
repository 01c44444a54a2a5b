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

cv::Mat pinhole_positions(const render::CameraIntrinsics& camera) {
  std::vector<cv::Point2f> px;
  px.reserve(static_cast<std::size_t>(camera.width) * static_cast<std::size_t>(camera.height));
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u)
      px.emplace_back(static_cast<float>(u), static_cast<float>(v));
  }
  std::vector<cv::Point2f> out;
  const cv::Matx33d K = K_of(camera);
  if (camera.distortion == render::DistortionModel::kEquidistant) {
    cv::fisheye::undistortPoints(
        px, out, K, D_of(camera), cv::noArray(), K,
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-12));
  } else {
    // Iterated to convergence: OpenCV's default 5 iterations leave 0.3 px near the corners.
    cv::undistortPoints(
        px, out, K, D_of(camera), cv::noArray(), K,
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-10));
  }
  return cv::Mat(camera.height, camera.width, CV_32FC2, out.data()).clone();
}

}  // namespace prenav::vision
