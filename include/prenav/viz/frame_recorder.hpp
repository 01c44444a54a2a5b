#pragma once
// What the image update saw and did with each frame, kept for display (viz/overlay.hpp,
// viz/mcap_bundle.hpp): a nav::FrameMeasurer that forwards every call to another and records
// the frame, the prior it was searched from and the result. It changes nothing: the inner
// measurer gets the very arguments and its result is returned as it is, so a run with a
// recorder gives the estimates of a run without one (test/apps/replay_viz_test.cpp).
#include <prenav/geo/relative_pose.hpp>
#include <prenav/nav/navigator.hpp>
#include <prenav/update/image_update.hpp>

#include <opencv2/core.hpp>

#include <map>
#include <memory>
#include <mutex>
#include <optional>

namespace prenav::viz {

/// One measured frame.
struct MeasuredFrame {
  double t_s = 0.0;         // capture time (the t_s the navigator passed)
  cv::Mat frame;            // the frame as delivered (before the navigator undistorts it), a copy
  geo::RelativePose prior;  // the predicted pose the search started from
  geo::Mat6 prior_cov = geo::Mat6::Zero();  // its covariance (RelativePose coordinates)
  update::UpdateResult result;              // status, reason, the measured pose, robust-weight mask
};

/// The records of a run, filled by RecordingMeasurer (any thread), taken by the owner.
class FrameRecords {
 public:
  void put(MeasuredFrame m);
  /// The record of the frame captured at t_s (within 1 us), removed; none when that frame
  /// was not measured (a repeated frame, a dropout, a frame refused before the search).
  std::optional<MeasuredFrame> take(double t_s);

 private:
  std::mutex mutex_;
  std::map<double, MeasuredFrame> by_time_;
};

/// Forwards to `inner` (owned) or `borrowed` (not owned) and records into `records`.
class RecordingMeasurer final : public nav::FrameMeasurer {
 public:
  RecordingMeasurer(std::unique_ptr<nav::FrameMeasurer> inner,
                    std::shared_ptr<FrameRecords> records);
  RecordingMeasurer(nav::FrameMeasurer* borrowed, std::shared_ptr<FrameRecords> records);
  update::UpdateResult measure(const geo::RelativePose& predicted, const geo::Mat6& prior,
                               const cv::Mat& frame, double t_s) override;

 private:
  std::unique_ptr<nav::FrameMeasurer> owned_;
  nav::FrameMeasurer* inner_;
  std::shared_ptr<FrameRecords> records_;
};

/// A factory whose measurers are `inner`'s, recorded into `records`.
nav::MeasurerFactory recording_factory(nav::MeasurerFactory inner,
                                       std::shared_ptr<FrameRecords> records);

}  // namespace prenav::viz
