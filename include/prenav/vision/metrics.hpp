#pragma once
// Image comparison metrics of the thesis, section 2.8, in OpenCV.
//
// Every metric compares two images in a "feature space" and scores them by the sum-squared
// difference (2.38) of the feature images:
//   ssd                 grayscale -> Gaussian blur (sigma 1 px) -> normalised intensity (2.37)
//   gradient            grayscale -> blur -> Prewitt Gx, Gy (2.39) -> Gx^2 + Gy^2 (2.40)
//                       -> normalised (2.41)
//   gradient_threshold  the normalised gradient magnitude set to 1 above the threshold and 0
//                       below (section 2.8.3); the threshold is in units of the magnitude's
//                       standard deviation above its mean (the normalised scale), so it does
//                       not depend on the image's brightness.
// The blur comes before the normalisation so a normalised image is exactly zero-mean and
// unit-variance (blur and the affine normalisation commute up to the standard deviation).
//
// A constant image (an empty sky, a tile where the tanker left the view) has no normalised
// form: its feature image is marked empty and it gets no score.
#include <prenav/io/enum_names.hpp>

#include <opencv2/core.hpp>

#include <limits>
#include <string>
#include <vector>

namespace prenav::io {
class ConfigNode;
}

namespace prenav::vision {

enum class Metric { kSsd, kGradient, kGradientThreshold };
inline constexpr io::EnumName<Metric> kMetricNames[] = {
    {Metric::kSsd, "ssd"},
    {Metric::kGradient, "gradient"},
    {Metric::kGradientThreshold, "gradient_threshold"}};

/// "ssd", "gradient", "gradient_threshold".
const char* metric_name(Metric metric);
/// The metric named `name`; std::invalid_argument for another word.
Metric metric_from_name(const std::string& name);
/// Every metric name, for CLI and config choices.
std::vector<std::string> metric_names();

struct MetricConfig {
  Metric metric = Metric::kSsd;
  double blur_sigma_px = 1.0;       // section 2.8.1
  double gradient_threshold = 1.0;  // section 2.8.3, in standard deviations of G_mag
  // An image whose intensity standard deviation (8-bit levels) is below this is constant.
  double min_stddev = 1e-3;

  /// Keys (all optional): metric (ssd|gradient|gradient_threshold), blur_sigma_px,
  /// gradient_threshold, min_stddev.
  static MetricConfig from_config(const io::ConfigNode& node);
};

/// A single-channel float image in [0, 255] from 8-bit gray, BGR or BGRA, 16-bit or float
/// (float is taken as already on the 8-bit scale). std::invalid_argument for others.
cv::Mat to_gray_float(const cv::Mat& image);

/// (2.37) in place: (I - mean) / sigma. Returns false (and leaves zeros) for a constant image.
bool normalize_in_place(cv::Mat& image_f32, double min_stddev);

/// (2.39)-(2.40): Gx^2 + Gy^2 of the Prewitt filter and its transpose, CV_32F.
cv::Mat prewitt_magnitude(const cv::Mat& image_f32);

/// An image in a metric's feature space.
struct FeatureImage {
  cv::Mat data;       // CV_32F, continuous
  bool empty = true;  // the image was constant: no normalised form, no score
};

/// The feature image of `image` (any type to_gray_float takes).
FeatureImage make_feature(const cv::Mat& image, const MetricConfig& config);

/// (2.38): sum over pixels of (a - b)^2; the images must have equal size.
double sum_squared_difference(const cv::Mat& a_f32, const cv::Mat& b_f32);

/// The score of every tile against the reference (camera) feature image, in parallel over
/// tiles: (2.38) between the tile's feature image and the reference. Empty tiles score
/// +infinity. When `features` is given it receives each tile's feature image.
std::vector<double> score_tiles(const std::vector<cv::Mat>& tiles, const FeatureImage& reference,
                                const MetricConfig& config,
                                std::vector<FeatureImage>* features = nullptr);

constexpr double kEmptyScore = std::numeric_limits<double>::infinity();

}  // namespace prenav::vision
