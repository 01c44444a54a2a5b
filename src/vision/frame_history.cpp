#include <prenav/vision/frame_history.hpp>

#include <algorithm>

namespace prenav::vision {

namespace {
constexpr std::uint64_t kFnvOffset = 14695981039346656037ULL;
constexpr std::uint64_t kFnvPrime = 1099511628211ULL;

std::uint64_t fnv1a(std::uint64_t h, const unsigned char* p, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= kFnvPrime;
  }
  return h;
}
}  // namespace

std::uint64_t frame_hash(const cv::Mat& frame) {
  std::uint64_t h = kFnvOffset;
  for (const int v : {frame.rows, frame.cols, frame.type()}) {
    const auto u = static_cast<std::uint32_t>(v);
    for (int b = 0; b < 4; ++b) {
      h ^= (u >> (8 * b)) & 0xFFu;
      h *= kFnvPrime;
    }
  }
  const std::size_t row_bytes = frame.cols * frame.elemSize();
  for (int y = 0; y < frame.rows; ++y) h = fnv1a(h, frame.ptr<unsigned char>(y), row_bytes);
  return h;
}

bool FrameHistory::repeated(const cv::Mat& frame, double t_s) {
  if (!(window_s_ > 0.0)) return false;
  while (!seen_.empty() && seen_.front().t_s <= t_s - window_s_) seen_.pop_front();
  const std::uint64_t h = frame_hash(frame);
  const bool again =
      std::any_of(seen_.begin(), seen_.end(), [h](const Seen& s) { return s.hash == h; });
  seen_.push_back(Seen{t_s, h});
  return again;
}

}  // namespace prenav::vision
