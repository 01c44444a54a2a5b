#pragma once
// The TUM trajectory format of trajectory tools such as evo.
#include <Eigen/Core>

#include <cstdint>
#include <cstdio>
#include <string>

namespace prenav::io {

/// TUM trajectory lines "timestamp tx ty tz qx qy qz qw" (seconds; Hamilton quaternion of the
/// rotation from the pose's frame to the reference frame). Flushed after each line so a run
/// that stops keeps what it wrote.
class TumWriter {
 public:
  /// std::runtime_error when it cannot be opened. `frames`, when given, is written first as a
  /// comment line: what the poses are (trajectory tools skip '#' lines).
  explicit TumWriter(const std::string& path, const std::string& frames = "");
  ~TumWriter();
  TumWriter(const TumWriter&) = delete;
  TumWriter& operator=(const TumWriter&) = delete;
  void write(std::int64_t t_ns, const Eigen::Vector3d& p, const Eigen::Matrix3d& C);

 private:
  std::FILE* f_ = nullptr;
};
/// One TUM line (no newline).
std::string tum_line(std::int64_t t_ns, const Eigen::Vector3d& p, const Eigen::Matrix3d& C);

}  // namespace prenav::io
