#include <prenav/filter/state.hpp>
#include <prenav/geo/rotation.hpp>
#include <prenav/nav/outputs.hpp>

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <type_traits>

namespace prenav::nav {

namespace {

// A pose of a child frame in a parent frame: position p, rotation R (child -> parent), the
// covariance of [dp; dtheta] with p_true = p + dp and R_true = exp([dtheta x]) R (dtheta in
// parent axes), and a velocity with its covariance.
struct Pose {
  geo::Vec3 p = geo::Vec3::Zero();
  geo::Mat3 R = geo::Mat3::Identity();
  geo::Mat6 cov = geo::Mat6::Zero();
  geo::Vec3 v = geo::Vec3::Zero();
  geo::Mat3 cov_v = geo::Mat3::Zero();
};

Pose pose_of(const Solution& s, OdometrySubject subject, ParentAxes axes) {
  const filter::RelativeNavSolution& r = s.relative;
  Pose out;
  if (subject == OdometrySubject::kTankerFromReceiver) {
    if (axes == ParentAxes::kLocalNed) {
      const geo::Mat3 C_W_n = r.C_L_n * r.C_L_W.transpose();
      out.p = r.p_LW_n_m;
      out.R = r.C_L_n;
      out.cov = r.cov_n;
      out.v = C_W_n * s.v_LW_W_m_per_s;
      out.cov_v = C_W_n * s.cov_v_LW_W * C_W_n.transpose();
    } else {
      out.p = r.p_LW_W_m;
      out.R = r.C_L_W;
      out.cov = r.cov_W;
      out.v = s.v_LW_W_m_per_s;
      out.cov_v = s.cov_v_LW_W;
    }
    return out;
  }
  // The receiver in the tanker's frame: q = -C^T p, R_q = C^T (C = C_L_W, p = p_LW_W). With
  // p_true = p + dp and C_true = exp([dphi x]) C:
  //   q_true = q - C^T dp - C^T [p x] dphi,   R_q,true = exp(-[(C^T dphi) x]) C^T.
  const geo::Mat3 Ct = r.C_L_W.transpose();
  out.p = -Ct * r.p_LW_W_m;
  out.R = Ct;
  geo::Mat6 J = geo::Mat6::Zero();
  J.block<3, 3>(0, 0) = -Ct;
  J.block<3, 3>(0, 3) = -Ct * geo::skew(r.p_LW_W_m);
  J.block<3, 3>(3, 3) = -Ct;
  out.cov = J * r.cov_W * J.transpose();
  out.v = -s.v_LW_W_m_per_s;  // the receiver's relative to the tanker, in its own body frame
  out.cov_v = s.cov_v_LW_W;
  return out;
}

// The upper-right triangle of a symmetric 6x6, row by row.
std::array<float, 21> upper_triangle(const geo::Mat6& M) {
  std::array<float, 21> out{};
  int k = 0;
  for (int i = 0; i < 6; ++i) {
    for (int j = i; j < 6; ++j) out[static_cast<std::size_t>(k++)] = static_cast<float>(M(i, j));
  }
  return out;
}

}  // namespace

std::int8_t odometry_quality(const Solution& s, double /*vision_timeout_s*/) {
  const Health& h = s.health;
  const Integrity& in = s.integrity;
  if (!h.covariance_finite || !in.pl.finite()) return -1;
  if (h.last_accepted_t_s < 0.0) return 0;
  if (in.alert || !(in.alert_limit_m > 0.0)) return 1;
  const double margin = 1.0 - in.pl.radial_m / in.alert_limit_m;  // in (0, 1]: no alert
  return static_cast<std::int8_t>(
      std::clamp(static_cast<int>(std::lround(100.0 * margin)), 2, 100));
}

MavlinkOdometry to_mavlink_odometry(const Solution& s, OdometrySubject subject, ParentAxes axes,
                                    double vision_timeout_s) {
  const Pose p = pose_of(s, subject, axes);
  MavlinkOdometry m;
  m.time_usec = static_cast<std::uint64_t>(std::llround(std::max(0.0, s.t_s) * 1e6));
  if (subject == OdometrySubject::kTankerFromReceiver) {
    m.frame_id = axes == ParentAxes::kLocalNed ? kMavFrameLocalNed : kMavFrameBodyFrd;
    m.child_frame_id = axes == ParentAxes::kLocalNed ? kMavFrameLocalNed : kMavFrameBodyFrd;
  } else {
    m.frame_id = kMavFrameLocalFrd;
    m.child_frame_id = kMavFrameBodyFrd;
  }
  m.x = static_cast<float>(p.p.x());
  m.y = static_cast<float>(p.p.y());
  m.z = static_cast<float>(p.p.z());
  const geo::Quat q = geo::dcm_to_quat(p.R);
  m.q = {static_cast<float>(q.w()), static_cast<float>(q.x()), static_cast<float>(q.y()),
         static_cast<float>(q.z())};
  m.vx = static_cast<float>(p.v.x());
  m.vy = static_cast<float>(p.v.y());
  m.vz = static_cast<float>(p.v.z());
  m.rollspeed = m.pitchspeed = m.yawspeed = 0.0f;  // not estimated: see outputs.hpp
  // Euler-angle covariance: R(rpy + d) = exp([(E d) x]) R(rpy) to first order, so the angle
  // errors are d = E^-1 dtheta.
  geo::Mat6 T = geo::Mat6::Identity();
  T.block<3, 3>(3, 3) = filter::detail::euler_rate_matrix(geo::dcm_to_euler(p.R)).inverse();
  m.pose_covariance = upper_triangle(T * p.cov * T.transpose());
  geo::Mat6 vel = geo::Mat6::Zero();
  vel.block<3, 3>(0, 0) = p.cov_v;
  vel.block<3, 3>(3, 3) =
      geo::Mat3::Identity() * (kUnestimatedRateSigma_rad_per_s * kUnestimatedRateSigma_rad_per_s);
  m.velocity_covariance = upper_triangle(vel);
  m.reset_counter = static_cast<std::uint8_t>(s.health.reacquisitions & 0xFF);
  m.estimator_type = kMavEstimatorVio;
  m.quality = odometry_quality(s, vision_timeout_s);
  return m;
}

RosPoseWithCovarianceStamped to_ros_pose(const Solution& s, OdometrySubject subject, RosAxes axes) {
  Pose p = pose_of(s, subject, ParentAxes::kBodyFrd);
  const char* suffix = axes == RosAxes::kFlu ? "_flu" : "_frd";
  if (axes == RosAxes::kFlu) {
    // FRD -> FLU in both frames: y and z turned (a rotation by pi about x, its own inverse).
    const geo::Mat3 F = geo::Vec3(1.0, -1.0, -1.0).asDiagonal();
    geo::Mat6 F6 = geo::Mat6::Zero();
    F6.block<3, 3>(0, 0) = F;
    F6.block<3, 3>(3, 3) = F;
    p.p = F * p.p;
    p.R = F * p.R * F;
    p.cov = F6 * p.cov * F6;
  }
  RosPoseWithCovarianceStamped r;
  // builtin_interfaces/Time: whole seconds (floor) and the nanoseconds after them.
  const std::int64_t t_ns = std::llround(s.t_s * 1e9);
  const std::int64_t sec = t_ns >= 0 ? t_ns / 1000000000 : -((-t_ns + 999999999) / 1000000000);
  r.stamp_sec = static_cast<std::int32_t>(sec);
  r.stamp_nanosec = static_cast<std::uint32_t>(t_ns - sec * 1000000000);
  const bool tanker = subject == OdometrySubject::kTankerFromReceiver;
  r.frame_id = std::string(tanker ? "receiver" : "tanker") + suffix;
  for (int k = 0; k < 3; ++k) r.position[k] = p.p(k);
  const geo::Quat q = geo::dcm_to_quat(p.R);
  r.orientation[0] = q.x();
  r.orientation[1] = q.y();
  r.orientation[2] = q.z();
  r.orientation[3] = q.w();
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) r.covariance[6 * i + j] = p.cov(i, j);
  }
  return r;
}

namespace {

void add(std::string& s, const char* name) {
  if (!s.empty()) s += ',';
  s += name;
}
void add_indexed(std::string& s, const char* name, int n) {
  for (int k = 0; k < n; ++k) add(s, (std::string(name) + "_" + std::to_string(k)).c_str());
}
template <typename T>
void num(std::string& s, T x) {
  char buf[40];
  if constexpr (std::is_floating_point_v<T>) {
    std::snprintf(buf, sizeof buf, sizeof(T) == sizeof(float) ? "%.9g" : "%.17g",
                  static_cast<double>(x));
  } else {
    std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(x));
  }
  if (!s.empty()) s += ',';
  s += buf;
}

}  // namespace

std::string csv_header(const MavlinkOdometry&) {
  std::string s;
  for (const char* n : {"time_usec", "frame_id", "child_frame_id", "x", "y", "z", "q_w", "q_x",
                        "q_y", "q_z", "vx", "vy", "vz", "rollspeed", "pitchspeed", "yawspeed"}) {
    add(s, n);
  }
  add_indexed(s, "pose_covariance", 21);
  add_indexed(s, "velocity_covariance", 21);
  for (const char* n : {"reset_counter", "estimator_type", "quality"}) add(s, n);
  return s;
}

std::string csv_line(const MavlinkOdometry& m) {
  std::string s;
  num(s, m.time_usec);
  num(s, m.frame_id);
  num(s, m.child_frame_id);
  for (float x : {m.x, m.y, m.z, m.q[0], m.q[1], m.q[2], m.q[3], m.vx, m.vy, m.vz, m.rollspeed,
                  m.pitchspeed, m.yawspeed}) {
    num(s, x);
  }
  for (float x : m.pose_covariance) num(s, x);
  for (float x : m.velocity_covariance) num(s, x);
  num(s, m.reset_counter);
  num(s, m.estimator_type);
  num(s, m.quality);
  return s;
}

std::string csv_header(const RosPoseWithCovarianceStamped&) {
  std::string s;
  for (const char* n :
       {"stamp_sec", "stamp_nanosec", "frame_id", "position_x", "position_y", "position_z",
        "orientation_x", "orientation_y", "orientation_z", "orientation_w"}) {
    add(s, n);
  }
  add_indexed(s, "covariance", 36);
  return s;
}

std::string csv_line(const RosPoseWithCovarianceStamped& r) {
  std::string s;
  num(s, r.stamp_sec);
  num(s, r.stamp_nanosec);
  s += "," + r.frame_id;
  for (double x : r.position) num(s, x);
  for (double x : r.orientation) num(s, x);
  for (double x : r.covariance) num(s, x);
  return s;
}

}  // namespace prenav::nav
