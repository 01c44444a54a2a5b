#include <prenav/io/config.hpp>
#include <prenav/sim/faults.hpp>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace prenav::sim {

FrameFault fault_from_name(const std::string& name) {
  return io::parse_name(eval::kFrameFaultNames, name, "frame fault");
}

namespace {

TimeWindow read_window(const io::ConfigNode& n, double duration_s) {
  TimeWindow w;
  w.start_s = n.get_in_range("start_s", 0.0, duration_s);
  w.duration_s = n.get_in_range("duration_s", 1e-3, 3600.0);
  n.finish();
  return w;
}

double read_probability(const io::ConfigNode& n) { return n.get_in_range("probability", 0.0, 1.0); }

}  // namespace

FaultConfig read_fault_config(const io::ConfigNode& node, double duration_s) {
  FaultConfig c;
  c.start_s = node.get_double_or("start_s", 0.0);
  if (c.start_s < 0.0 || c.start_s > duration_s) {
    node.fail("start_s", fmt::format("must be in [0, {}] (the scenario's duration), got {}",
                                     duration_s, c.start_s));
  }
  // Optional sub-mappings through has(); register their names so finish() can suggest them.
  for (const char* k : {"blank", "occlusion", "stale", "image_dropout", "imu_dropout"}) {
    if (!node.has(k)) (void)node.get_string_or(k, "");
  }
  if (node.has("blank")) {
    const io::ConfigNode b = node.child("blank");
    c.blank_probability = read_probability(b);
    c.blank_level = b.get_double_or("level", 0.0);
    if (!(c.blank_level >= 0.0 && c.blank_level <= 255.0)) {
      b.fail("level", fmt::format("an 8-bit level in [0, 255], got {}", c.blank_level));
    }
    b.finish();
  }
  if (node.has("occlusion")) {
    const io::ConfigNode o = node.child("occlusion");
    c.occlusion_probability = read_probability(o);
    c.occluder = o.get_enum_or("kind", kOccluderNames, c.occluder);
    const bool boom = c.occluder == FaultConfig::Occluder::kBoom;
    c.occlusion_size_px = o.get_double_or("size_px", boom ? 30.0 : 60.0);
    if (!(c.occlusion_size_px >= 1.0 && c.occlusion_size_px <= 4096.0)) {
      o.fail("size_px", fmt::format("must be in [1, 4096] px, got {}", c.occlusion_size_px));
    }
    c.occlusion_level = o.get_double_or("level", boom ? 40.0 : 255.0);
    if (!(c.occlusion_level >= 0.0 && c.occlusion_level <= 255.0)) {
      o.fail("level", fmt::format("an 8-bit level in [0, 255], got {}", c.occlusion_level));
    }
    o.finish();
  }
  if (node.has("stale")) {
    const io::ConfigNode s = node.child("stale");
    c.stale_probability = read_probability(s);
    c.stale_age_s = s.get_in_range("age_s", 1e-3, 3600.0);
    s.finish();
  }
  if (c.blank_probability + c.occlusion_probability + c.stale_probability > 1.0 + 1e-12) {
    node.fail(node.has("stale") ? "stale" : "occlusion",
              "the blank, occlusion and stale probabilities must sum to at most 1");
  }
  if (node.has("image_dropout"))
    c.image_dropout = read_window(node.child("image_dropout"), duration_s);
  if (node.has("imu_dropout")) c.imu_dropout = read_window(node.child("imu_dropout"), duration_s);
  node.finish();
  return c;
}

FrameFault draw_frame_fault(const FaultConfig& c, double t_rel_s, std::mt19937_64& rng) {
  const double u = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
  if (c.image_dropout.contains(t_rel_s)) return FrameFault::kDropout;
  if (t_rel_s < c.start_s) return FrameFault::kNone;
  double edge = c.blank_probability;
  if (u < edge) return FrameFault::kBlank;
  edge += c.occlusion_probability;
  if (u < edge) return FrameFault::kOccluded;
  edge += c.stale_probability;
  if (u < edge) return FrameFault::kStale;
  return FrameFault::kNone;
}

void blank_frame(cv::Mat& frame, double level) { frame.setTo(cv::Scalar::all(level)); }

void glare_blob(cv::Mat& frame, cv::Point2d centre, double radius_px, double level) {
  CV_Assert(frame.type() == CV_8UC1);
  const double soft = std::max(1.0, radius_px / 4.0);
  const double outer = radius_px + soft;
  const int y0 = std::max(0, static_cast<int>(std::floor(centre.y - outer)));
  const int y1 = std::min(frame.rows - 1, static_cast<int>(std::ceil(centre.y + outer)));
  const int x0 = std::max(0, static_cast<int>(std::floor(centre.x - outer)));
  const int x1 = std::min(frame.cols - 1, static_cast<int>(std::ceil(centre.x + outer)));
  for (int y = y0; y <= y1; ++y) {
    auto* row = frame.ptr<std::uint8_t>(y);
    for (int x = x0; x <= x1; ++x) {
      const double r = std::hypot(x - centre.x, y - centre.y);
      // Full level inside the radius, a linear blend to the scene over the soft edge.
      const double a = std::clamp((outer - r) / soft, 0.0, 1.0);
      if (a <= 0.0) continue;
      row[x] = cv::saturate_cast<std::uint8_t>(a * level + (1.0 - a) * row[x]);
    }
  }
}

void boom_bar(cv::Mat& frame, cv::Point2d top, cv::Point2d bottom, double width_px, double level) {
  CV_Assert(frame.type() == CV_8UC1);
  cv::line(frame, cv::Point(cvRound(top.x), cvRound(top.y)),
           cv::Point(cvRound(bottom.x), cvRound(bottom.y)), cv::Scalar::all(level),
           std::max(1, cvRound(width_px)), cv::LINE_AA);
}

void occlude(cv::Mat& frame, const FaultConfig& c, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double w = frame.cols;
  const double h = frame.rows;
  if (c.occluder == FaultConfig::Occluder::kGlare) {
    // Over the middle half of the frame, where the tanker is.
    const cv::Point2d centre(w * (0.25 + 0.5 * u(rng)), h * (0.25 + 0.5 * u(rng)));
    glare_blob(frame, centre, c.occlusion_size_px, c.occlusion_level);
  } else {
    // The boom hangs from above the view: from the top edge's middle third, slanted.
    const double x_top = w * (1.0 / 3.0 + u(rng) / 3.0);
    const double x_bottom = x_top + w * (u(rng) - 0.5) * 0.5;
    boom_bar(frame, {x_top, -1.0}, {x_bottom, h * (0.6 + 0.4 * u(rng))}, c.occlusion_size_px,
             c.occlusion_level);
  }
}

}  // namespace prenav::sim
