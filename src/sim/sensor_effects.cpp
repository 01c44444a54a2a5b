#include <prenav/sim/sensor_effects.hpp>

#include <opencv2/imgproc.hpp>

namespace prenav::sim {

void apply_sensor_effects(cv::Mat& frame, const ImageSensorConfig& image, std::mt19937_64& rng) {
  if (image.blur_sigma_px > 0.0) {
    cv::GaussianBlur(frame, frame, cv::Size(), image.blur_sigma_px, image.blur_sigma_px);
  }
  if (image.noise_sigma > 0.0) {
    cv::Mat f;
    frame.convertTo(f, CV_32F);
    cv::Mat noise(f.size(), CV_32F);
    cv::RNG cv_rng(rng());
    cv_rng.fill(noise, cv::RNG::NORMAL, 0.0, image.noise_sigma);
    f += noise;
    f.convertTo(frame, CV_8U);  // the sensor quantises and saturates
  }
}

}  // namespace prenav::sim
