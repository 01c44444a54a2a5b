#pragma once
// The occlusion check of an image update: how much of the camera frame the best-matching
// render leaves unexplained. A converged search on a partly occluded frame (sun glare, the
// boom across the view) still returns a pose - the least-squares fit of the visible part,
// pulled by the occluder - and its residual is small on average; but the occluder leaves a
// compact region that no pose of the model explains. Silhouette edge errors of a correct
// match (sub-pixel rasterisation, airframe jitter) are thin bands; sensor noise is
// independent per pixel. So:
//   1. photometric fit frame ~ gain * render + offset (the camera's gain and level are
//      unknown; the metrics normalise them away too), least squares, refitted twice on the
//      pixels it already explains so an occluder does not bias it;
//   2. both blurred by the metric's blur (as the search compared them), a pixel is
//      unexplained when |frame - fit| exceeds residual_level;
//   3. a morphological opening with a min_width_px square removes regions narrower than that
//      (edge bands, noise specks);
//   4. the remaining area, relative to the rendered silhouette's area, above max_fraction
//      means the frame is occluded.
// An unmodelled difference of the airframe itself (a different tanker model) leaves the same
// signature: the check assumes the predicted model matches the tanker (see README).
#include <opencv2/core.hpp>

namespace prenav::io {
class ConfigNode;
}

namespace prenav::vision {

struct OcclusionConfig {
  bool enabled = true;
  // 8-bit levels. The model's IR contrast is ~115-255 levels against the cold sky; a correct
  // match leaves residuals of a few levels off the edges (blurred sensor noise: sigma / (2
  // sqrt(pi) blur_sigma), 3.6 levels at 5% noise and 1 px).
  double residual_level = 30.0;
  int min_width_px = 5;        // square structuring element of the opening (full resolution)
  double max_fraction = 0.05;  // unexplained area / rendered silhouette area

  /// Keys (all optional): enabled, residual_level, min_width_px, max_fraction.
  static OcclusionConfig from_config(const io::ConfigNode& node);
};

struct UnexplainedRegion {
  double gain = 1.0;  // frame ~ gain * render + offset
  double offset = 0.0;
  int area_px = 0;        // unexplained pixels after the opening
  int silhouette_px = 0;  // pixels of the render above its background
  double fraction = 0.0;  // area_px / silhouette_px (infinite for an empty render)
  cv::Rect bounds;        // bounding box of the unexplained pixels
};

/// Steps 1-4 above for a frame and the render of the best pose at the same size (single
/// channel, 8-bit or float on the 8-bit scale). `blur_sigma_px`: the metric's blur at this
/// resolution; `min_width_px` is scaled by `downscale` (the images' pixels are that many
/// full-resolution pixels wide). std::invalid_argument for mismatched sizes.
UnexplainedRegion unexplained_region(const cv::Mat& frame, const cv::Mat& render,
                                     const OcclusionConfig& config, double blur_sigma_px,
                                     int downscale = 1);

/// Whether the region exceeds the configured fraction (always false when disabled).
inline bool occluded(const UnexplainedRegion& u, const OcclusionConfig& c) {
  return c.enabled && u.fraction > c.max_fraction;
}
/// The same for an unexplained fraction of the silhouette computed elsewhere (the direct
/// search's check on its fitted model).
inline bool occluded_fraction(double fraction, const OcclusionConfig& c) {
  return c.enabled && fraction > c.max_fraction;
}

}  // namespace prenav::vision
