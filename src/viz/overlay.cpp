#include <prenav/vision/undistort.hpp>
#include <prenav/viz/overlay.hpp>

#include <fmt/core.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <stdexcept>

namespace prenav::viz {

namespace {

namespace fs = std::filesystem;

// BGR colours: the prior's edges, the fit's, the down-weighted tint, the curves.
const cv::Scalar kPrior(0, 165, 255);
const cv::Scalar kFit(60, 255, 60);
const cv::Scalar kTint(255, 0, 255);
const cv::Scalar kError(255, 255, 255);
const cv::Scalar kSigma(80, 80, 255);
constexpr int kBarPx = 52;     // the status bar under the image
constexpr int kPanelPx = 320;  // the side panel's width
// The panel's log scale: 1 cm to 100 m spans the tracking error and the acquisition.
constexpr double kLogLo = -2.0, kLogHi = 2.0;

// The model's silhouette edges, at the display scale, of a render (sky 0).
cv::Mat edges_of(const cv::Mat& tile, const cv::Size& display) {
  cv::Mat mask = tile > 0, big, edges;
  cv::resize(mask, big, display, 0, 0, cv::INTER_NEAREST);
  cv::morphologyEx(big, edges, cv::MORPH_GRADIENT, cv::Mat());
  return edges;
}

void tint(cv::Mat& bgr, const cv::Mat& mask, const cv::Scalar& colour, double alpha) {
  cv::Mat solid(bgr.size(), bgr.type(), colour), blended;
  cv::addWeighted(bgr, 1.0 - alpha, solid, alpha, 0.0, blended);
  blended.copyTo(bgr, mask);
}

std::string fixed(double x, int decimals) {
  return std::isfinite(x) ? fmt::format("{:.{}f}", x, decimals) : std::string("-");
}

}  // namespace

std::string outcome_text(const FrameStatus& s) {
  std::string t = nav::outcome_name(s.outcome);
  if (!s.reason.empty()) t += ": " + s.reason;
  return t;
}

OverlayWriter::OverlayWriter(const render::Mesh& mesh, const render::RendererConfig& believed,
                             OverlayOptions options)
    : options_(std::move(options)), config_(believed) {
  config_.downscale = 1;
  config_.max_tiles = 2;
  config_.geometry_outputs = false;
  renderer_ = std::make_unique<render::BatchRenderer>(config_, mesh);
  undistort_ = std::make_unique<vision::Undistorter>(config_.camera);
  options_.scale = std::max(1, options_.scale);
  if (!options_.dir.empty()) fs::create_directories(options_.dir);
  if (!options_.dir.empty() && options_.video) {
    const cv::Size size(config_.camera.width * options_.scale + kPanelPx,
                        config_.camera.height * options_.scale + kBarPx);
    // The container is guessed from the extension: the temporary keeps ".mp4".
    video_tmp_ = (fs::path(options_.dir) / "overlay.tmp.mp4").string();
    video_path_ = (fs::path(options_.dir) / "overlay.mp4").string();
    video_ = std::make_unique<cv::VideoWriter>(
        video_tmp_, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), options_.fps, size, true);
    if (!video_->isOpened()) {
      throw std::runtime_error("cannot open an MP4 (mp4v) video for writing at " + video_tmp_ +
                               " (OpenCV's video writer)");
    }
  }
}

OverlayWriter::~OverlayWriter() {
  if (video_ && video_->isOpened()) {
    video_->release();
    std::error_code ec;
    fs::remove(video_tmp_, ec);  // not closed: the previous video stays
  }
}

std::string OverlayWriter::video_path() const { return video_path_; }

void OverlayWriter::note(double t_s, double err_m, double sigma_m) {
  history_.push_back({t_s, err_m, sigma_m});
}

void OverlayWriter::draw_panel(cv::Mat& panel, double t_now) const {
  panel.setTo(cv::Scalar(24, 24, 24));
  const int left = 40, right = panel.cols - 8, top = 24, bottom = panel.rows - 28;
  double t0 = history_.empty() ? 0.0 : history_.front().t_s;
  double t1 = std::max(t_now, t0 + 10.0);
  for (const Point& p : history_) t1 = std::max(t1, p.t_s);
  const auto px = [&](double t) {
    return left + static_cast<int>(std::lround((t - t0) / (t1 - t0) * (right - left)));
  };
  const auto py = [&](double v) {
    const double l = std::clamp(std::log10(std::max(v, 1e-9)), kLogLo, kLogHi);
    return bottom -
           static_cast<int>(std::lround((l - kLogLo) / (kLogHi - kLogLo) * (bottom - top)));
  };
  const cv::Scalar grid(70, 70, 70), text(200, 200, 200);
  for (int e = static_cast<int>(kLogLo); e <= static_cast<int>(kLogHi); ++e) {
    const int y = py(std::pow(10.0, e));
    cv::line(panel, {left, y}, {right, y}, grid, 1);
    const std::string label = e < 0 ? fmt::format("{:g}", std::pow(10.0, e))
                                    : fmt::format("{}", static_cast<int>(std::pow(10.0, e)));
    cv::putText(panel, label, {2, y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.35, text, 1, cv::LINE_AA);
  }
  cv::putText(panel, "radial error (white), 3 sigma (red), m", {left - 36, 14},
              cv::FONT_HERSHEY_SIMPLEX, 0.38, text, 1, cv::LINE_AA);
  cv::putText(panel, fmt::format("t (s): {:.0f} .. {:.0f}", t0, t1), {left, panel.rows - 8},
              cv::FONT_HERSHEY_SIMPLEX, 0.38, text, 1, cv::LINE_AA);
  const auto curve = [&](auto value, const cv::Scalar& colour) {
    bool have = false;
    cv::Point last;
    for (const Point& p : history_) {
      const double v = value(p);
      if (!std::isfinite(v) || p.t_s > t_now + 1e-9) {
        have = false;
        continue;
      }
      const cv::Point q(px(p.t_s), py(v));
      if (have) cv::line(panel, last, q, colour, 1, cv::LINE_AA);
      last = q;
      have = true;
    }
  };
  curve([](const Point& p) { return 3.0 * p.sigma_m; }, kSigma);
  curve([](const Point& p) { return p.err_m; }, kError);
  cv::line(panel, {px(t_now), top}, {px(t_now), bottom}, cv::Scalar(120, 120, 120), 1);
}

cv::Mat OverlayWriter::compose(const cv::Mat& raw, const MeasuredFrame* m, const FrameStatus& s) {
  const int w = config_.camera.width, h = config_.camera.height, k = options_.scale;
  const cv::Size display(w * k, h * k);
  cv::Mat out(display.height + kBarPx, display.width + kPanelPx, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::Mat image = out(cv::Rect(0, 0, display.width, display.height));
  // The frame the image update searched: undistorted with the believed lens, 8-bit.
  cv::Mat gray;
  if (!raw.empty()) {
    cv::Mat u = undistort_->apply(raw);
    if (u.depth() != CV_8U) u.convertTo(u, CV_8U);
    if (u.channels() == 3) cv::cvtColor(u, u, cv::COLOR_BGR2GRAY);
    cv::resize(u, gray, display, 0, 0, cv::INTER_LINEAR);
    cv::cvtColor(gray, image, cv::COLOR_GRAY2BGR);
  }
  if (m != nullptr) {
    if (!m->result.downweighted.empty()) {
      cv::Mat mask;
      cv::resize(m->result.downweighted, mask, display, 0, 0, cv::INTER_NEAREST);
      tint(image, mask, kTint, 0.45);
    }
    std::vector<geo::RelativePose> poses{m->prior};
    const bool fitted = m->result.ok();
    if (fitted) poses.push_back(m->result.measurement.pose);
    const render::Atlas& atlas = renderer_->render(poses);
    image.setTo(kPrior, edges_of(atlas.tile(0), display));
    if (fitted) image.setTo(kFit, edges_of(atlas.tile(1), display));
  }
  // The status bar.
  const cv::Scalar white(235, 235, 235);
  const bool accepted = s.outcome == nav::FrameOutcome::kAccepted;
  std::string line1 =
      fmt::format("t {:.1f} s  {}  NIS {}  PL {} m (AL {}{})  err {} m  3sig {} m", s.t_s,
                  nav::outcome_name(s.outcome), fixed(s.nis, 2), fixed(s.pl_radial_m, 2),
                  fixed(s.alert_limit_m, 1), s.alert ? ", alert" : "", fixed(s.err_m, 3),
                  fixed(3.0 * s.sigma_m, 3));
  cv::putText(out, line1, {6, display.height + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              accepted ? kFit : kPrior, 1, cv::LINE_AA);
  std::string line2 = s.reason.empty() ? std::string(
                                             "orange: model at the prior   green: at the fit   "
                                             "magenta: pixels the robust fit down-weighted")
                                       : s.reason;
  if (line2.size() > 130) line2 = line2.substr(0, 127) + "...";
  cv::putText(out, line2, {6, display.height + 42}, cv::FONT_HERSHEY_SIMPLEX, 0.42, white, 1,
              cv::LINE_AA);
  cv::Mat panel = out(cv::Rect(display.width, 0, kPanelPx, display.height));
  draw_panel(panel, s.t_s);
  return out;
}

cv::Mat OverlayWriter::add(const cv::Mat& raw, const MeasuredFrame* m, const FrameStatus& s) {
  cv::Mat picture = compose(raw, m, s);
  if (video_) video_->write(picture);
  if (!options_.dir.empty() && options_.pngs) {
    const std::string path =
        (fs::path(options_.dir) / fmt::format("frame_{:06d}.png", frames_)).string();
    if (!cv::imwrite(path, picture)) throw std::runtime_error("cannot write " + path);
  }
  ++frames_;
  return picture;
}

void OverlayWriter::close() {
  if (!video_) return;
  video_->release();
  fs::rename(video_tmp_, video_path_);
  video_.reset();
  video_tmp_.clear();
}

}  // namespace prenav::viz
