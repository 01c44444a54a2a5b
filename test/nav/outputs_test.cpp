// The solution as MAVLink ODOMETRY (#331) and ROS geometry_msgs/PoseWithCovariance, checked
// against the messages' published definitions: MAVLink's q is (w, x, y, z) rotating the child
// frame into the parent, pose_covariance the row-major upper-right triangle of the 6x6 of
// (x, y, z, roll, pitch, yaw); ROS's orientation is (x, y, z, w) and its covariance the
// row-major 6x6 of (x, y, z, rotation about the parent's X, Y, Z). The covariances are checked
// against Jacobians by finite differences of the definitions, not of the code's formulas.
#include <prenav/geo/rotation.hpp>
#include <prenav/nav/outputs.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

namespace prenav::nav {
namespace {

using geo::Mat3;
using geo::Mat6;
using geo::Vec3;
using geo::Vec6;

// A solution with a general pose and a full, distinct covariance.
Solution solution() {
  Solution s;
  s.t_s = 12.345678;
  s.relative.p_LW_W_m = Vec3(40.0, -3.0, -9.5);
  s.relative.C_L_W = geo::euler_to_dcm(Vec3(0.1, -0.2, 0.3));
  s.relative.C_L_n = geo::euler_to_dcm(Vec3(0.05, 0.02, 1.2));
  s.relative.p_LW_n_m = Vec3(10.0, 20.0, -5.0);
  Mat6 A;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) A(i, j) = 0.01 * std::sin(1.0 + i + 7.0 * j);
  }
  s.relative.cov_W = A * A.transpose() + 1e-4 * Mat6::Identity();
  s.relative.cov_n = 2.0 * s.relative.cov_W;
  s.v_LW_W_m_per_s = Vec3(0.5, -0.2, 0.1);
  s.cov_v_LW_W = Vec3(0.01, 0.02, 0.03).asDiagonal();
  s.health.covariance_finite = true;
  s.health.last_accepted_t_s = 12.0;
  s.health.vision_ok = true;
  s.health.reacquisitions = 258;  // wraps at 256
  s.integrity.pl.position_W_m = Vec3(0.3, 0.2, 0.4);
  s.integrity.pl.radial_m = 0.6;
  s.integrity.pl.attitude_W_deg = Vec3(0.5, 0.5, 0.5);
  s.integrity.alert_limit_m = 3.0;
  s.integrity.alert = false;
  return s;
}

// The index of (i, j), i <= j, in a row-major upper-right triangle of a 6x6.
int triangle_index(int i, int j) { return i * 6 - i * (i - 1) / 2 + (j - i); }

// J of f at 0 by central differences (f: R^6 -> R^6).
Mat6 numeric_jacobian(const std::function<Vec6(const Vec6&)>& f) {
  Mat6 J;
  const double h = 1e-6;
  for (int k = 0; k < 6; ++k) {
    Vec6 d = Vec6::Zero();
    d(k) = h;
    J.col(k) = (f(d) - f(-d)) / (2.0 * h);
  }
  return J;
}

Vec6 pose_vector(const Vec3& p, const Mat3& R) {
  Vec6 v;
  v << p, geo::dcm_to_euler(R);
  return v;
}

TEST(MavlinkOdometry, TankerFromReceiverFollowsTheMessageDefinition) {
  const Solution s = solution();
  const MavlinkOdometry m = to_mavlink_odometry(s, OdometrySubject::kTankerFromReceiver);
  EXPECT_EQ(m.time_usec, 12345678u);
  EXPECT_EQ(m.frame_id, 12);        // MAV_FRAME_BODY_FRD
  EXPECT_EQ(m.child_frame_id, 12);  // MAV_FRAME_BODY_FRD
  EXPECT_FLOAT_EQ(m.x, 40.0f);
  EXPECT_FLOAT_EQ(m.y, -3.0f);
  EXPECT_FLOAT_EQ(m.z, -9.5f);
  // q = (w, x, y, z) with v_parent = q v_child q*.
  const geo::Quat q(m.q[0], m.q[1], m.q[2], m.q[3]);
  const Vec3 v(1.0, 2.0, 3.0);
  EXPECT_LT((q * v - s.relative.C_L_W * v).norm(), 1e-6);
  // Covariance of (x, y, z, roll, pitch, yaw): the Euler angles of exp([dphi x]) C.
  const Mat6 J = numeric_jacobian([&](const Vec6& d) {
    return pose_vector(s.relative.p_LW_W_m + d.head<3>(),
                       geo::exp_so3(d.tail<3>()) * s.relative.C_L_W);
  });
  const Mat6 expected = J * s.relative.cov_W * J.transpose();
  for (int i = 0; i < 6; ++i) {
    for (int j = i; j < 6; ++j) {
      EXPECT_NEAR(m.pose_covariance[static_cast<std::size_t>(triangle_index(i, j))], expected(i, j),
                  1e-6 * expected.cwiseAbs().maxCoeff())
          << "(" << i << ", " << j << ")";
    }
  }
  EXPECT_EQ(triangle_index(5, 5), 20);
  // Linear velocity known; the angular speeds are required floats with no "unknown" value
  // (issue 21 M1): 0, not estimated, with a 1 rad/s sigma. The covariance is either unknown
  // (NaN first element, the rest ignored) or all finite: here all finite.
  EXPECT_FLOAT_EQ(m.vx, 0.5f);
  for (float w : {m.rollspeed, m.pitchspeed, m.yawspeed}) EXPECT_EQ(w, 0.0f);
  EXPECT_FLOAT_EQ(m.velocity_covariance[0], 0.01f);
  EXPECT_FLOAT_EQ(m.velocity_covariance[triangle_index(2, 2)], 0.03f);
  for (int i = 3; i < 6; ++i) {
    EXPECT_FLOAT_EQ(m.velocity_covariance[static_cast<std::size_t>(triangle_index(i, i))], 1.0f);
  }
  EXPECT_FLOAT_EQ(m.velocity_covariance[triangle_index(0, 3)], 0.0f);
  for (float c : m.velocity_covariance) EXPECT_TRUE(std::isfinite(c));
  for (float c : m.pose_covariance) EXPECT_TRUE(std::isfinite(c));
  EXPECT_EQ(m.reset_counter, 2);   // 258 mod 256
  EXPECT_EQ(m.estimator_type, 3);  // MAV_ESTIMATOR_TYPE_VIO: an INS aided by a camera
  EXPECT_EQ(m.quality, 80);        // 100 (1 - PL 0.6 m / AL 3 m)
  // NED axes: the pose resolved in the NED frame at the receiver.
  const MavlinkOdometry n =
      to_mavlink_odometry(s, OdometrySubject::kTankerFromReceiver, ParentAxes::kLocalNed);
  EXPECT_EQ(n.frame_id, 1);  // MAV_FRAME_LOCAL_NED
  EXPECT_FLOAT_EQ(n.x, 10.0f);
  EXPECT_LT((geo::Quat(n.q[0], n.q[1], n.q[2], n.q[3]) * v - s.relative.C_L_n * v).norm(), 1e-6);
}

TEST(MavlinkOdometry, ReceiverFromTankerIsTheInversePoseWithItsCovariance) {
  const Solution s = solution();
  const MavlinkOdometry m = to_mavlink_odometry(s, OdometrySubject::kReceiverFromTanker);
  EXPECT_EQ(m.frame_id, 20);        // MAV_FRAME_LOCAL_FRD: the tanker's body frame
  EXPECT_EQ(m.child_frame_id, 12);  // MAV_FRAME_BODY_FRD: the receiver's
  const Mat3& C = s.relative.C_L_W;
  const Vec3 q_L = -C.transpose() * s.relative.p_LW_W_m;  // the receiver in L
  EXPECT_NEAR(m.x, q_L.x(), 1e-5);
  EXPECT_NEAR(m.y, q_L.y(), 1e-5);
  EXPECT_NEAR(m.z, q_L.z(), 1e-5);
  const Vec3 v(0.3, -1.0, 2.0);
  EXPECT_LT((geo::Quat(m.q[0], m.q[1], m.q[2], m.q[3]) * v - C.transpose() * v).norm(), 1e-6);
  // The inverse of the perturbed pose (p + dp, exp([dphi x]) C), as Euler angles.
  const Mat6 J = numeric_jacobian([&](const Vec6& d) {
    const Mat3 Cd = geo::exp_so3(d.tail<3>()) * C;
    return pose_vector(-Cd.transpose() * (s.relative.p_LW_W_m + d.head<3>()), Cd.transpose());
  });
  const Mat6 expected = J * s.relative.cov_W * J.transpose();
  for (int i = 0; i < 6; ++i) {
    for (int j = i; j < 6; ++j) {
      EXPECT_NEAR(m.pose_covariance[static_cast<std::size_t>(triangle_index(i, j))], expected(i, j),
                  1e-6 * expected.cwiseAbs().maxCoeff())
          << "(" << i << ", " << j << ")";
    }
  }
  EXPECT_FLOAT_EQ(m.vx, -0.5f);
}

// Issue 21: the NED variant (ParentAxes::kLocalNed) publishes the pose, its covariance and the
// velocity in the NED frame at the receiver: the covariance is cov_n's (of [dp_n; dphi_n])
// through the Euler angles of exp([dphi x]) C_L_n, and the relative velocity is v_LW_W
// rotated into n by C_W_n = C_L_n C_L_W^T, its covariance C_W_n cov_v C_W_n^T. The fixture's
// cov_n is 2 cov_W and its C_L_n far from C_L_W (0.9 rad of yaw apart), so neither the body-axes
// covariance nor the unrotated velocity passes. Float storage: 1e-6 relative.
TEST(MavlinkOdometry, LocalNedPublishesTheNedCovarianceAndVelocity) {
  const Solution s = solution();
  const MavlinkOdometry n =
      to_mavlink_odometry(s, OdometrySubject::kTankerFromReceiver, ParentAxes::kLocalNed);
  const Mat6 J = numeric_jacobian([&](const Vec6& d) {
    return pose_vector(s.relative.p_LW_n_m + d.head<3>(),
                       geo::exp_so3(d.tail<3>()) * s.relative.C_L_n);
  });
  const Mat6 expected = J * s.relative.cov_n * J.transpose();
  for (int i = 0; i < 6; ++i) {
    for (int j = i; j < 6; ++j) {
      EXPECT_NEAR(n.pose_covariance[static_cast<std::size_t>(triangle_index(i, j))], expected(i, j),
                  1e-6 * expected.cwiseAbs().maxCoeff())
          << "(" << i << ", " << j << ")";
    }
  }
  const Mat3 C_W_n = s.relative.C_L_n * s.relative.C_L_W.transpose();
  const Vec3 v = C_W_n * s.v_LW_W_m_per_s;
  const Mat3 cov_v = C_W_n * s.cov_v_LW_W * C_W_n.transpose();
  EXPECT_NEAR(n.vx, v.x(), 1e-6);
  EXPECT_NEAR(n.vy, v.y(), 1e-6);
  EXPECT_NEAR(n.vz, v.z(), 1e-6);
  for (int i = 0; i < 3; ++i) {
    for (int j = i; j < 3; ++j) {
      EXPECT_NEAR(n.velocity_covariance[static_cast<std::size_t>(triangle_index(i, j))],
                  cov_v(i, j), 1e-6 * cov_v.cwiseAbs().maxCoeff())
          << "(" << i << ", " << j << ")";
    }
  }
}

// Quality is the share of the alert limit that the protection level leaves free.
TEST(MavlinkOdometry, QualityFollowsTheProtectionLevelAndTheAlert) {
  Solution s = solution();
  s.integrity.alert_limit_m = 3.0;
  s.integrity.alert = false;
  s.integrity.pl.radial_m = 0.75;
  s.integrity.pl.attitude_W_deg.setConstant(1.0);
  EXPECT_EQ(odometry_quality(s, 3.0), 75);  // 100 (1 - 0.75 / 3)
  s.integrity.pl.radial_m = 2.25;
  EXPECT_EQ(odometry_quality(s, 3.0), 25);
  s.integrity.pl.radial_m = 2.999;
  EXPECT_EQ(odometry_quality(s, 3.0), 2);  // no alert: never the worst
  s.integrity.pl.radial_m = 3.5;
  s.integrity.alert = true;
  EXPECT_EQ(odometry_quality(s, 3.0), 1);  // the worst, but not failed
  s.health.last_accepted_t_s = -1.0;
  EXPECT_EQ(odometry_quality(s, 3.0), 0);  // no frame accepted yet: unknown
  s.health.last_accepted_t_s = 1.0;
  s.integrity.pl.radial_m = std::numeric_limits<double>::infinity();
  EXPECT_EQ(odometry_quality(s, 3.0), -1);  // no bound: failed
  s.integrity.pl.radial_m = 1.0;
  s.health.covariance_finite = false;
  EXPECT_EQ(odometry_quality(s, 3.0), -1);  // failed
}

TEST(RosPose, FrdAndFluFollowTheMessageDefinition) {
  const Solution s = solution();
  const RosPoseWithCovarianceStamped frd =
      to_ros_pose(s, OdometrySubject::kTankerFromReceiver, RosAxes::kFrd);
  // std_msgs/Header: stamp (sec, nanosec) and frame_id; the message has no child frame.
  EXPECT_EQ(frd.stamp_sec, 12);
  EXPECT_EQ(frd.stamp_nanosec, 345678000u);
  EXPECT_EQ(frd.frame_id, "receiver_frd");
  EXPECT_EQ(csv_header(frd).substr(0, 37), "stamp_sec,stamp_nanosec,frame_id,posi");
  EXPECT_EQ(csv_header(frd).find("child"), std::string::npos);
  EXPECT_EQ(csv_line(frd).substr(0, 29), "12,345678000,receiver_frd,40,");
  EXPECT_DOUBLE_EQ(frd.position[1], -3.0);
  // orientation = (x, y, z, w).
  const geo::Quat q(frd.orientation[3], frd.orientation[0], frd.orientation[1], frd.orientation[2]);
  const Vec3 v(1.0, 2.0, 3.0);
  EXPECT_LT((q * v - s.relative.C_L_W * v).norm(), 1e-12);
  // Row-major 6x6 of (x, y, z, rotation about X, Y, Z of the parent): the estimate's [dp; dphi]
  // as it is (dphi is a rotation about the parent's axes).
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) {
      EXPECT_DOUBLE_EQ(frd.covariance[6 * i + j], s.relative.cov_W(i, j));
    }
  }
  // REP 103 body axes: x forward, y left, z up in both frames.
  const RosPoseWithCovarianceStamped flu = to_ros_pose(s, OdometrySubject::kTankerFromReceiver);
  EXPECT_EQ(flu.frame_id, "receiver_flu");
  EXPECT_DOUBLE_EQ(flu.position[0], 40.0);
  EXPECT_DOUBLE_EQ(flu.position[1], 3.0);
  EXPECT_DOUBLE_EQ(flu.position[2], 9.5);
  const Mat3 F = Vec3(1.0, -1.0, -1.0).asDiagonal();
  const geo::Quat qf(flu.orientation[3], flu.orientation[0], flu.orientation[1],
                     flu.orientation[2]);
  EXPECT_LT((qf * v - F * s.relative.C_L_W * F * v).norm(), 1e-12);
  // The y variance is the y variance, the y-z covariance keeps its sign, x-y flips.
  EXPECT_DOUBLE_EQ(flu.covariance[6 * 1 + 1], s.relative.cov_W(1, 1));
  EXPECT_DOUBLE_EQ(flu.covariance[6 * 1 + 2], s.relative.cov_W(1, 2));
  EXPECT_DOUBLE_EQ(flu.covariance[6 * 0 + 1], -s.relative.cov_W(0, 1));
}

}  // namespace
}  // namespace prenav::nav
