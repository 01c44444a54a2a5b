#include <prenav/geo/rotation.hpp>
#include <prenav/io/tum.hpp>

#include <fmt/core.h>

#include "text.hpp"
#include <cstdio>
#include <stdexcept>

namespace prenav::io {

// ---- TUM ------------------------------------------------------------------------------------

std::string tum_line(std::int64_t t_ns, const Eigen::Vector3d& p, const Eigen::Matrix3d& C) {
  const geo::Quat q = geo::dcm_to_quat(C);
  const bool neg = t_ns < 0;
  const std::uint64_t a =
      neg ? static_cast<std::uint64_t>(-(t_ns + 1)) + 1 : static_cast<std::uint64_t>(t_ns);
  // Exact decimal seconds from the integer nanoseconds.
  return fmt::format("{}{}.{:09d} {} {} {} {} {} {} {}", neg ? "-" : "", a / 1000000000ULL,
                     a % 1000000000ULL, fmt17(p.x()), fmt17(p.y()), fmt17(p.z()), fmt17(q.x()),
                     fmt17(q.y()), fmt17(q.z()), fmt17(q.w()));
}

TumWriter::TumWriter(const std::string& path, const std::string& frames) : file_(path) {
  if (!frames.empty()) file_.write("# " + frames + "\n");
  file_.write("# timestamp tx ty tz qx qy qz qw\n");
  file_.flush();
}

void TumWriter::write(std::int64_t t_ns, const Eigen::Vector3d& p, const Eigen::Matrix3d& C) {
  file_.write(tum_line(t_ns, p, C) + "\n");
  file_.flush();
}

}  // namespace prenav::io
