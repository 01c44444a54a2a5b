#include <prenav/io/config.hpp>
#include <prenav/vision/metrics.hpp>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace prenav::vision {

const char* metric_name(Metric metric) { return io::name_of(kMetricNames, metric); }

std::vector<std::string> metric_names() { return io::names_of(kMetricNames); }

Metric metric_from_name(const std::string& name) {
  return io::parse_name(kMetricNames, name, "metric");
}

MetricConfig MetricConfig::from_config(const io::ConfigNode& node) {
  MetricConfig c;
  c.metric = node.get_enum_or("metric", kMetricNames, c.metric);
  c.blur_sigma_px = node.get_nonnegative_or("blur_sigma_px", c.blur_sigma_px);
  c.gradient_threshold = node.get_double_or("gradient_threshold", c.gradient_threshold);
  c.min_stddev = node.get_positive_or("min_stddev", c.min_stddev);
  node.finish();
  return c;
}

cv::Mat to_gray_float(const cv::Mat& image) {
  if (image.empty()) throw std::invalid_argument("to_gray_float: empty image");
  cv::Mat gray;
  switch (image.channels()) {
    case 1:
      gray = image;
      break;
    case 3:
      cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
      break;
    case 4:
      cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
      break;
    default:
      throw std::invalid_argument("to_gray_float: 1, 3 or 4 channels expected");
  }
  cv::Mat out;
  switch (gray.depth()) {
    case CV_8U:
      gray.convertTo(out, CV_32F);
      break;
    case CV_16U:
      gray.convertTo(out, CV_32F, 255.0 / 65535.0);
      break;
    case CV_32F:
      out = gray.clone();
      break;
    case CV_64F:
      gray.convertTo(out, CV_32F);
      break;
    default:
      throw std::invalid_argument("to_gray_float: 8U, 16U, 32F or 64F depth expected");
  }
  return out;
}

bool normalize_in_place(cv::Mat& image_f32, double min_stddev) {
  // Two passes (the mean, then the spread about it) with OpenCV's vectorised sum and dot:
  // several times faster than cv::meanStdDev on float images and as accurate.
  const auto n = static_cast<double>(image_f32.total());
  const double mean = cv::sum(image_f32)[0] / n;
  image_f32.convertTo(image_f32, CV_32F, 1.0, -mean);
  const double stddev = std::sqrt(std::max(0.0, image_f32.dot(image_f32) / n));
  if (!(stddev >= min_stddev)) {
    image_f32.setTo(0.0f);
    return false;
  }
  // (2.37)
  image_f32.convertTo(image_f32, CV_32F, 1.0 / stddev);
  return true;
}

cv::Mat prewitt_magnitude(const cv::Mat& image_f32) {
  // (2.39): F for Gx; its transpose for Gy. filter2D correlates; the sign is irrelevant once
  // squared in (2.40).
  static const cv::Mat kx = (cv::Mat_<float>(3, 3) << -1, 0, 1, -1, 0, 1, -1, 0, 1);
  static const cv::Mat ky = kx.t();
  cv::Mat gx, gy;
  cv::filter2D(image_f32, gx, CV_32F, kx, cv::Point(-1, -1), 0.0, cv::BORDER_REPLICATE);
  cv::filter2D(image_f32, gy, CV_32F, ky, cv::Point(-1, -1), 0.0, cv::BORDER_REPLICATE);
  cv::Mat mag = gx.mul(gx) + gy.mul(gy);  // (2.40)
  return mag;
}

FeatureImage make_feature(const cv::Mat& image, const MetricConfig& config) {
  FeatureImage f;
  cv::Mat gray = to_gray_float(image);
  // A constant input stays constant through every step: decide emptiness on the input so a
  // faint blur residue cannot pass as a target. (On 8-bit gray input, the renderer's tiles,
  // the statistics of the 8-bit image: the same numbers, much faster than on float.)
  cv::Scalar mean, stddev;
  cv::meanStdDev(image.type() == CV_8UC1 ? image : gray, mean, stddev);
  if (!(stddev[0] >= config.min_stddev)) {
    f.data = cv::Mat::zeros(gray.size(), CV_32F);
    f.empty = true;
    return f;
  }
  if (config.blur_sigma_px > 0.0) {
    cv::GaussianBlur(gray, gray, cv::Size(0, 0), config.blur_sigma_px, config.blur_sigma_px,
                     cv::BORDER_REPLICATE);
  }
  if (config.metric == Metric::kSsd) {
    f.empty = !normalize_in_place(gray, 1e-12);
    f.data = gray;
    return f;
  }
  cv::Mat mag = prewitt_magnitude(gray);
  f.empty = !normalize_in_place(mag, 1e-12);  // (2.41)
  if (!f.empty && config.metric == Metric::kGradientThreshold) {
    cv::threshold(mag, mag, config.gradient_threshold, 1.0, cv::THRESH_BINARY);  // 2.8.3
  }
  f.data = mag;
  return f;
}

double sum_squared_difference(const cv::Mat& a_f32, const cv::Mat& b_f32) {
  if (a_f32.size() != b_f32.size() || a_f32.type() != b_f32.type()) {
    throw std::invalid_argument("sum_squared_difference: images differ in size or type");
  }
  // (2.38); the difference image then its vectorised dot product (faster than cv::norm).
  thread_local cv::Mat d;
  cv::subtract(a_f32, b_f32, d);
  return d.dot(d);
}

std::vector<double> score_tiles(const std::vector<cv::Mat>& tiles, const FeatureImage& reference,
                                const MetricConfig& config, std::vector<FeatureImage>* features) {
  const int n = static_cast<int>(tiles.size());
  std::vector<double> scores(tiles.size(), kEmptyScore);
  std::vector<FeatureImage> local(features ? 0 : tiles.size());
  std::vector<FeatureImage>& out = features ? *features : local;
  out.assign(tiles.size(), FeatureImage{});
  for (const cv::Mat& t : tiles) {
    if (t.size() != reference.data.size()) {
      throw std::invalid_argument("score_tiles: a tile differs in size from the reference");
    }
  }
  cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& range) {
    for (int k = range.start; k < range.end; ++k) {
      out[k] = make_feature(tiles[k], config);
      if (!out[k].empty && !reference.empty) {
        scores[k] = sum_squared_difference(out[k].data, reference.data);
      }
    }
  });
  return scores;
}

}  // namespace prenav::vision
