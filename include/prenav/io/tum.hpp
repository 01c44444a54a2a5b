#pragma once
// The TUM trajectory format of trajectory tools such as evo.
#include <prenav/io/atomic_file.hpp>

#include <Eigen/Core>

#include <cstdint>
#include <cstdio>
#include <string>

namespace prenav::io {

/// TUM trajectory lines "timestamp tx ty tz qx qy qz qw" (seconds; Hamilton quaternion of the
/// rotation from the pose's frame to the reference frame), written as an AtomicFile: flushed
/// after each line into its temporary, and put in place by commit() (a run that stops commits
/// what it wrote; a failed write, or a writer destroyed uncommitted, leaves the old file).
class TumWriter {
 public:
  /// std::runtime_error when it cannot be opened. `frames`, when given, is written first as a
  /// comment line: what the poses are (trajectory tools skip '#' lines).
  explicit TumWriter(const std::string& path, const std::string& frames = "");
  TumWriter(const TumWriter&) = delete;
  TumWriter& operator=(const TumWriter&) = delete;
  /// std::runtime_error naming the file when the line cannot be written.
  void write(std::int64_t t_ns, const Eigen::Vector3d& p, const Eigen::Matrix3d& C);
  void commit() { file_.commit(); }

 private:
  AtomicFile file_;
};
/// One TUM line (no newline).
std::string tum_line(std::int64_t t_ns, const Eigen::Vector3d& p, const Eigen::Matrix3d& C);

}  // namespace prenav::io
