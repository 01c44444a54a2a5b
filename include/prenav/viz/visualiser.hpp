#pragma once
// What prenav_replay and prenav_sim show of one run when asked (--overlay DIR, --mcap FILE):
// the image update's records of each frame (viz/frame_recorder.hpp) turned into overlay
// pictures (viz/overlay.hpp: the MP4 and PNGs) and into the folder scripts/write_mcap.py
// makes the MCAP file of (viz/mcap_bundle.hpp). Fed one logged row at a time, in order.
#include <prenav/eval/run_log.hpp>
#include <prenav/filter/state.hpp>
#include <prenav/ins/nav_state.hpp>
#include <prenav/nav/navigator.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/viz/frame_recorder.hpp>
#include <prenav/viz/mcap_bundle.hpp>
#include <prenav/viz/overlay.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

namespace prenav::viz {

struct VizOptions {
  std::string overlay_dir;  // empty: no video or PNGs
  bool overlay_pngs = false;
  double overlay_fps = 4.0;
  std::string mcap_path;  // empty: no MCAP; else its bundle goes to mcap_bundle_dir()
  bool any() const { return !overlay_dir.empty() || !mcap_path.empty(); }
};

/// Where the MCAP's input folder is made (beside the MCAP file, removed once it is written).
std::string mcap_bundle_dir(const std::string& mcap_path);

/// One logged row, as the apps have it.
struct VizRow {
  std::int64_t t_ns = 0;
  double t_s = 0.0;        // since the start of the run
  double frame_t_s = 0.0;  // the capture time the frame was fed with (navigator seconds)
  const eval::RunSample* sample = nullptr;
  const nav::Solution* estimate = nullptr;
  const filter::RelativeNavSolution* truth = nullptr;  // null: no truth at this row
  const ins::NavState* receiver = nullptr;             // null: unknown
  // The frame as delivered, when the caller has it: drawn (without edges) when the image
  // update did not record the frame (refused before the search); may be empty.
  cv::Mat pixels;
};

class Visualiser {
 public:
  /// `records`: where the recorders put the frames (null: a new store, see records()).
  Visualiser(const VizOptions& options, std::shared_ptr<FrameRecords> records,
             const render::Mesh& mesh, const render::RendererConfig& believed,
             const filter::CameraMount& mount, const std::string& name,
             const std::string& receiver_source);
  ~Visualiser();
  /// Hand these to viz::RecordingMeasurer / recording_factory.
  std::shared_ptr<FrameRecords> records() const { return records_; }
  void row(const VizRow& r);
  /// Closes the video and the bundle's rows.
  void finish();
  int overlay_frames() const { return overlay_ ? overlay_->frames() : 0; }
  std::string video_path() const { return overlay_ ? overlay_->video_path() : std::string(); }

 private:
  VizOptions options_;
  std::shared_ptr<FrameRecords> records_;
  std::unique_ptr<OverlayWriter> overlay_;
  std::unique_ptr<McapBundle> bundle_;
};

/// The status line of a row: its outcome, the reason of a refusal, NIS, protection level,
/// error and sigma (radial).
FrameStatus frame_status(const eval::RunSample& sample, double t_s, const MeasuredFrame* record);

}  // namespace prenav::viz
