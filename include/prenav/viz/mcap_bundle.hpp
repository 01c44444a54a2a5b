#pragma once
// The folder prenav_replay and prenav_sim hand to scripts/write_mcap.py, which turns it into
// an MCAP file with Foxglove's schemas (the Python `mcap` library writes it; see README,
// "Seeing what the estimator sees"). One run:
//   meta.json    the run's name, the camera (intrinsics, mount in the receiver body W), where
//                the receiver's pose comes from (truth or estimate)
//   mesh.json    the prediction model in the tanker body frame L: vertex positions (m, flat
//                x y z) and triangle indices
//   rows.jsonl   one JSON object per logged row: t_ns, the estimated tanker pose in W
//                (p_LW_W_m, q_L_W as x y z w, the 6x6 covariance of [dp; dphi] in W), the
//                truth's (or null), the receiver's pose in a local NED frame at its first
//                position (or null), the frame index (or null), outcome, reason, NIS,
//                protection levels, alert, error and 1 sigma (null where unknown)
//   images/cam_NNNNNN.png, images/overlay_NNNNNN.jpg   frame NNNNNN as delivered, and its
//                overlay (viz/overlay.hpp)
// Numbers that are not finite are written as null (JSON has no NaN).
#include <prenav/eval/run_log.hpp>
#include <prenav/filter/state.hpp>
#include <prenav/ins/nav_state.hpp>
#include <prenav/render/camera.hpp>
#include <prenav/render/model.hpp>
#include <prenav/viz/overlay.hpp>

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

namespace prenav::io {
class AtomicFile;
}

namespace prenav::viz {

/// One logged row as the bundle stores it.
struct BundleRow {
  std::int64_t t_ns = 0;
  filter::RelativeNavSolution estimate;
  std::optional<filter::RelativeNavSolution> truth;
  std::optional<ins::NavState> receiver;  // the receiver body W in ECEF (truth or estimate)
  int frame = -1;                         // images/*_NNNNNN.png, -1: no frame at this row
  FrameStatus status;
  const eval::RunSample* sample = nullptr;  // errors, sigmas, protection levels
};

class McapBundle {
 public:
  /// Makes `dir` (emptied first) and writes meta.json and mesh.json. `receiver_source`:
  /// "truth" or "estimate".
  McapBundle(std::string dir, const std::string& name, const render::Mesh& mesh,
             const render::CameraIntrinsics& camera, const filter::CameraMount& mount,
             const std::string& receiver_source);
  ~McapBundle();
  McapBundle(const McapBundle&) = delete;
  McapBundle& operator=(const McapBundle&) = delete;

  /// Stores a frame (as delivered) and its overlay; returns its index.
  int frame(const cv::Mat& raw, const cv::Mat& overlay);
  void row(const BundleRow& r);
  /// Closes rows.jsonl.
  void finish();
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  std::unique_ptr<io::AtomicFile> rows_;
  std::optional<geo::Vec3> origin_e_;  // the local NED frame's origin (first receiver position)
  int frames_ = 0;
};

}  // namespace prenav::viz
