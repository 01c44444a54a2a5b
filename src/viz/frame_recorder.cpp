#include <prenav/viz/frame_recorder.hpp>

#include <cmath>
#include <stdexcept>

namespace prenav::viz {

void FrameRecords::put(MeasuredFrame m) {
  const std::lock_guard<std::mutex> lock(mutex_);
  const double t = m.t_s;
  by_time_[t] = std::move(m);
}

std::optional<MeasuredFrame> FrameRecords::take(double t_s) {
  const std::lock_guard<std::mutex> lock(mutex_);
  // Capture times round-trip through ns timestamps: 1 us is far below any frame period.
  constexpr double kMatch_s = 1e-6;
  auto it = by_time_.lower_bound(t_s - kMatch_s);
  if (it == by_time_.end() || std::abs(it->first - t_s) > kMatch_s) return std::nullopt;
  MeasuredFrame m = std::move(it->second);
  // Older records belong to frames whose rows have passed: drop them with this one.
  by_time_.erase(by_time_.begin(), std::next(it));
  return m;
}

RecordingMeasurer::RecordingMeasurer(std::unique_ptr<nav::FrameMeasurer> inner,
                                     std::shared_ptr<FrameRecords> records)
    : owned_(std::move(inner)), inner_(owned_.get()), records_(std::move(records)) {
  if (inner_ == nullptr || !records_) throw std::invalid_argument("RecordingMeasurer: null");
}

RecordingMeasurer::RecordingMeasurer(nav::FrameMeasurer* borrowed,
                                     std::shared_ptr<FrameRecords> records)
    : inner_(borrowed), records_(std::move(records)) {
  if (inner_ == nullptr || !records_) throw std::invalid_argument("RecordingMeasurer: null");
}

update::UpdateResult RecordingMeasurer::measure(const geo::RelativePose& predicted,
                                                const geo::Mat6& prior, const cv::Mat& frame,
                                                double t_s) {
  update::UpdateResult r = inner_->measure(predicted, prior, frame, t_s);
  MeasuredFrame m;
  m.t_s = t_s;
  m.frame = frame.clone();
  m.prior = predicted;
  m.prior_cov = prior;
  m.result = r;
  records_->put(std::move(m));
  return r;
}

nav::MeasurerFactory recording_factory(nav::MeasurerFactory inner,
                                       std::shared_ptr<FrameRecords> records) {
  return [inner = std::move(inner), records = std::move(records)] {
    return std::make_unique<RecordingMeasurer>(inner(), records);
  };
}

}  // namespace prenav::viz
