// The direct search's compared region (ROI) of a level, rebuilt as the pose moves the
// model's image, and that motion.
#include <opencv2/imgproc.hpp>

#include "direct_search_parts.hpp"
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace prenav::update::detail {

Coverage coverage_of(const cv::Mat& surface) {
  Coverage c;
  c.tile = surface.size();
  int x0 = surface.cols, y0 = surface.rows, x1 = -1, y1 = -1;
  for (int y = 0; y < surface.rows; ++y) {
    const auto* q = surface.ptr<cv::Vec4f>(y);
    for (int x = 0; x < surface.cols; ++x) {
      if (!(q[x][3] > 0.5f)) continue;
      ++c.count;
      x0 = std::min(x0, x);
      x1 = std::max(x1, x);
      y0 = std::min(y0, y);
      y1 = std::max(y1, y);
      c.box_L.extend(Eigen::Vector3f(q[x][0], q[x][1], q[x][2]));
    }
  }
  if (c.count > 0) c.box = cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
  return c;
}

// The ROI of a render (its 8-bit image and coverage) for a level.
Roi make_roi(const cv::Mat& image, const Coverage& coverage, int margin_px, int reach_px,
             double sigma) {
  const cv::Rect box = coverage.box;
  const cv::Rect tile(0, 0, coverage.tile.width, coverage.tile.height);
  Roi roi;
  const int grow = margin_px + reach_px;
  roi.rect =
      cv::Rect(box.x - grow, box.y - grow, box.width + 2 * grow, box.height + 2 * grow) & tile;
  roi.ext = cv::Rect(roi.rect.x - reach_px, roi.rect.y - reach_px, roi.rect.width + 2 * reach_px,
                     roi.rect.height + 2 * reach_px) &
            tile;
  // Edges: where the render changes between neighbours (silhouette, parts against parts),
  // grown by the blur's reach and the margin the pose may move within the level.
  cv::Mat edges;
  cv::morphologyEx(image(roi.rect), edges, cv::MORPH_GRADIENT, cv::Mat());
  edges = edges > 0;
  // The blurred edge's gradient reaches 3 sigma (a pixel for the Scharr kernel).
  const int band = static_cast<int>(std::ceil(3.0 * sigma + 1.0 + kSlackPx));
  cv::dilate(edges, edges,
             cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * band + 1, 2 * band + 1)));
  const int w = roi.rect.width;
  std::vector<float> mult;
  roi.ys.reserve(static_cast<std::size_t>(roi.rect.area()));
  roi.xs.reserve(static_cast<std::size_t>(roi.rect.area()));
  for (int y = 0; y < roi.rect.height; ++y) {
    const std::uint8_t* e = edges.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      if (e[x] != 0) {
        roi.ys.push_back(y);
        roi.xs.push_back(x);
        mult.push_back(1.0f);
      } else if (y % kGrid == kGrid / 2 && x % kGrid == kGrid / 2) {
        roi.ys.push_back(y);
        roi.xs.push_back(x);
        mult.push_back(static_cast<float>(kGrid * kGrid));
      }
    }
  }
  roi.mult = Eigen::Map<const VecXf>(mult.data(), static_cast<Eigen::Index>(mult.size()));
  return roi;
}

// The robust weights of a linearisation on ROI `from` carried to the pixels of ROI `to` (a new
// ROI after the pose moved past the band's slack): each pixel's weight factor where `from`
// had it, 1 where it did not, times its multiplicity in `to`. The fit then starts from the
// weights it had converged to, as it does on an unchanged ROI, instead of from scratch.
VecXf carry_weights(const Roi& from, const VecXf& w_from, const Roi& to, cv::Size tile) {
  cv::Mat f(tile, CV_32F, cv::Scalar(-1.0f));
  for (std::size_t k = 0; k < from.ys.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    f.ptr<float>(from.rect.y + from.ys[k])[from.rect.x + from.xs[k]] = w_from(i) / from.mult(i);
  }
  VecXf w(static_cast<Eigen::Index>(to.ys.size()));
  for (std::size_t k = 0; k < to.ys.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    const float c = f.ptr<float>(to.rect.y + to.ys[k])[to.rect.x + to.xs[k]];
    w(i) = (c < 0.0f ? 1.0f : c) * to.mult(i);
  }
  return w;
}

// How far (the level's pixels) the image of the box's corners moves from pose a to pose b.
double image_motion(const render::CameraIntrinsics& cam, const Eigen::AlignedBox3f& box,
                    const RelativePose& a, const RelativePose& b) {
  double m = 0.0;
  for (int c = 0; c < 8; ++c) {
    const geo::Vec3 q = box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(c)).cast<double>();
    const geo::Vec3 pa = a.s_c + a.C_L_c * q, pb = b.s_c + b.C_L_c * q;
    if (!(pa.z() > 1e-3) || !(pb.z() > 1e-3)) return 1e9;
    m = std::max(m, (cam.project(pa) - cam.project(pb)).norm());
  }
  return m;
}

}  // namespace prenav::update::detail
