#pragma once
// The overlay: each camera frame as the image update saw it (undistorted with the believed
// lens), the prediction model's edges at the prior pose (orange) and at the fitted pose
// (green) drawn over it, the pixels the robust fit down-weighted tinted magenta, a status
// line (time, outcome and reason, NIS, protection level, error against truth where known)
// and a side panel with the error and its 3 sigma against time on a log scale (acquisition
// and tracking both readable). Written as an MP4 (OpenCV's writer, mp4v) and, on request, as
// PNGs. Display only: nothing here feeds back into the estimate.
#include <prenav/nav/outcome.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/viz/frame_recorder.hpp>

#include <opencv2/core.hpp>

#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace cv {
class VideoWriter;
}

namespace prenav::vision {
class Undistorter;
}

namespace prenav::viz {

struct OverlayOptions {
  std::string dir;    // where overlay.mp4 and the PNGs go; empty: compose only
  bool video = true;  // dir/overlay.mp4
  bool pngs = false;  // dir/frame_NNNNNN.png, one per composed frame
  double fps = 4.0;   // video frames per second (a 1 Hz camera plays 4x faster)
  int scale = 2;      // the camera image is drawn this many times larger
};

/// What the status line says of one frame.
struct FrameStatus {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double t_s = 0.0;  // since the start of the run
  nav::FrameOutcome outcome = nav::FrameOutcome::kNone;
  std::string reason;         // why it was refused (empty when accepted)
  double nis = kNaN;          // of a measured frame
  double pl_radial_m = kNaN;  // radial protection level
  double alert_limit_m = kNaN;
  bool alert = false;
  double err_m = kNaN;    // radial position error against truth (NaN: no truth)
  double sigma_m = kNaN;  // the filter's radial 1 sigma
};

class OverlayWriter {
 public:
  /// `believed`: the navigator's renderer configuration (its camera and lens); the mesh is
  /// the prediction model. Throws std::runtime_error when the video cannot be opened.
  OverlayWriter(const render::Mesh& mesh, const render::RendererConfig& believed,
                OverlayOptions options);
  ~OverlayWriter();
  OverlayWriter(const OverlayWriter&) = delete;
  OverlayWriter& operator=(const OverlayWriter&) = delete;

  /// One point of the side panel's curves (every logged row, with or without a frame).
  void note(double t_s, double err_m, double sigma_m);
  /// The picture of one frame: `raw` the frame as delivered (8-bit), `m` the image update's
  /// record of it (null: the frame was not measured: no edges, no tint).
  cv::Mat compose(const cv::Mat& raw, const MeasuredFrame* m, const FrameStatus& s);
  /// compose() and write it (video, PNG); returns the picture.
  cv::Mat add(const cv::Mat& raw, const MeasuredFrame* m, const FrameStatus& s);
  /// Finish the video and rename it into place (written to a temporary until then).
  void close();
  int frames() const { return frames_; }
  /// The path of the video (empty without one).
  std::string video_path() const;

 private:
  void draw_panel(cv::Mat& panel, double t_now) const;
  OverlayOptions options_;
  render::RendererConfig config_;
  std::unique_ptr<render::BatchRenderer> renderer_;
  std::unique_ptr<vision::Undistorter> undistort_;
  std::unique_ptr<cv::VideoWriter> video_;
  std::string video_tmp_, video_path_;
  struct Point {
    double t_s, err_m, sigma_m;
  };
  std::vector<Point> history_;
  int frames_ = 0;
};

/// The short name of an outcome with its reason, for a status line.
std::string outcome_text(const FrameStatus& s);

}  // namespace prenav::viz
