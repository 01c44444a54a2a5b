#pragma once
// Stale-frame detection: a camera frame bit-identical to one already received is a stuck or
// replayed buffer, not a new exposure - a live sensor's noise never repeats a frame exactly.
// An image update on it would measure the pose of another time; the NIS gate catches that
// only once the pose has moved by several sigmas (a formation at rest barely moves in 3 s),
// so the stream is checked before the search.
//
// A 64-bit FNV-1a hash of the pixels (and size and type) is kept for every frame of the last
// window_s seconds; a collision of two different frames in that window has a probability of
// about n^2 / 2^65 (n frames), negligible.
#include <opencv2/core.hpp>

#include <cstdint>
#include <deque>

namespace prenav::vision {

/// FNV-1a over the frame's size, type and pixels, row by row (any layout).
std::uint64_t frame_hash(const cv::Mat& frame);

class FrameHistory {
 public:
  /// window_s <= 0: no check (repeated() is always false, nothing is kept).
  explicit FrameHistory(double window_s) : window_s_(window_s) {}

  /// Whether `frame` equals a frame received in (t_s - window_s, t_s]; the frame is then
  /// recorded as received at t_s. Times must not decrease.
  bool repeated(const cv::Mat& frame, double t_s);

  [[nodiscard]] std::size_t size() const { return seen_.size(); }

 private:
  struct Seen {
    double t_s;
    std::uint64_t hash;
  };
  double window_s_;
  std::deque<Seen> seen_;
};

}  // namespace prenav::vision
