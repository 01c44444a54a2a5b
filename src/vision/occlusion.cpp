#include <prenav/io/config.hpp>
#include <prenav/vision/metrics.hpp>
#include <prenav/vision/occlusion.hpp>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace prenav::vision {

OcclusionConfig OcclusionConfig::from_config(const io::ConfigNode& node) {
  OcclusionConfig c;
  c.enabled = node.get_bool_or("enabled", c.enabled);
  c.residual_level = node.get_in_range_or("residual_level", 1, 255, c.residual_level);
  c.min_width_px = node.get_int_in_range_or("min_width_px", 1, 64, c.min_width_px);
  c.max_fraction = node.get_in_range_or("max_fraction", 0.0, 1.0, c.max_fraction);
  node.finish();
  return c;
}

namespace {

// Least-squares gain and offset of frame ~ gain * render + offset over the masked pixels; a
// render without contrast there gets gain 1 (only the level is fitted).
void fit_photometric(const cv::Mat& f, const cv::Mat& r, const cv::Mat& mask, double* gain,
                     double* offset) {
  cv::Scalar mf, sf, mr, sr;
  cv::meanStdDev(f, mf, sf, mask);
  cv::meanStdDev(r, mr, sr, mask);
  const double var_r = sr[0] * sr[0];
  if (!(var_r > 1e-6)) {
    *gain = 1.0;
    *offset = mf[0] - mr[0];
    return;
  }
  cv::Mat fr;
  cv::multiply(f, r, fr);
  const double cov = cv::mean(fr, mask)[0] - mf[0] * mr[0];
  *gain = cov / var_r;
  *offset = mf[0] - *gain * mr[0];
}

}  // namespace

UnexplainedRegion unexplained_region(const cv::Mat& frame, const cv::Mat& render,
                                     const OcclusionConfig& config, double blur_sigma_px,
                                     int downscale) {
  if (frame.size() != render.size()) {
    throw std::invalid_argument("unexplained_region: frame and render sizes differ");
  }
  cv::Mat f = to_gray_float(frame).clone();
  cv::Mat r = to_gray_float(render).clone();
  if (blur_sigma_px > 0.0) {
    cv::GaussianBlur(f, f, cv::Size(), blur_sigma_px, blur_sigma_px, cv::BORDER_REPLICATE);
    cv::GaussianBlur(r, r, cv::Size(), blur_sigma_px, blur_sigma_px, cv::BORDER_REPLICATE);
  }
  UnexplainedRegion u;
  double r_min = 0.0;
  cv::minMaxLoc(r, &r_min);
  u.silhouette_px = cv::countNonZero(r > r_min + 1.0);

  cv::Mat inliers(f.size(), CV_8U, cv::Scalar(255));
  cv::Mat residual;
  for (int pass = 0; pass < 3; ++pass) {
    fit_photometric(f, r, inliers, &u.gain, &u.offset);
    cv::Mat predicted;
    r.convertTo(predicted, CV_32F, u.gain, u.offset);
    cv::absdiff(f, predicted, residual);
    inliers = residual <= config.residual_level;
    if (cv::countNonZero(inliers) < 16) inliers.setTo(255);  // nothing left to fit: use all
  }
  cv::Mat outliers = residual > config.residual_level;
  const int w = std::max(1, (config.min_width_px + downscale - 1) / downscale);
  if (w > 1) {
    cv::morphologyEx(outliers, outliers, cv::MORPH_OPEN,
                     cv::getStructuringElement(cv::MORPH_RECT, cv::Size(w, w)));
  }
  u.area_px = cv::countNonZero(outliers);
  if (u.area_px > 0) u.bounds = cv::boundingRect(outliers);
  u.fraction = u.silhouette_px > 0 ? static_cast<double>(u.area_px) / u.silhouette_px
                                   : std::numeric_limits<double>::infinity();
  return u;
}

}  // namespace prenav::vision
