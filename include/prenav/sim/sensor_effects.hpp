#pragma once
// The simple sensor effects of a scenario's image block (sim/scenario.hpp ImageSensorConfig):
// a Gaussian blur and white noise, quantised and saturated into 8 bits. One function, so the
// simulator and the Python truth rig draw a frame's noise alike (one draw of `rng` seeds it).
#include <prenav/sim/scenario.hpp>

#include <opencv2/core.hpp>

#include <random>

namespace prenav::sim {

/// Blur `frame` (8-bit) by blur_sigma_px and add N(0, noise_sigma^2) levels, in place; each is
/// skipped when its sigma is 0. The noise takes one draw of `rng`.
void apply_sensor_effects(cv::Mat& frame, const ImageSensorConfig& image, std::mt19937_64& rng);

}  // namespace prenav::sim
