#pragma once
// The navigator's solution in the two conventions autopilots and ROS take: the field layout of
// MAVLink's ODOMETRY message (#331, common.xml) and of ROS
// geometry_msgs/PoseWithCovarianceStamped.
// Plain structs with the messages' fields, units and orders - no MAVLink or ROS dependency:
// copy the fields into mavlink_msg_odometry_pack() or a geometry_msgs message (README shows
// how).
//
// What the pose is (OdometrySubject):
//   kTankerFromReceiver  the tanker's pose as the receiver sees it - what the navigator
//                        estimates: the tanker's reference point and attitude relative to the
//                        receiver body frame W (FRD), or resolved in the NED frame at the
//                        receiver.
//   kReceiverFromTanker  the receiver's pose in the tanker's body frame L (FRD): the frame a
//                        station-keeping controller flies in (a local frame moving with the
//                        tanker).
#include <prenav/nav/navigator.hpp>

#include <array>
#include <cstdint>
#include <string>

namespace prenav::nav {

enum class OdometrySubject : std::uint8_t { kTankerFromReceiver, kReceiverFromTanker };
/// The axes of the parent frame of a kTankerFromReceiver pose.
enum class ParentAxes : std::uint8_t { kBodyFrd, kLocalNed };

// MAVLink enum values used (common.xml).
inline constexpr std::uint8_t kMavFrameLocalNed = 1;    // MAV_FRAME_LOCAL_NED
inline constexpr std::uint8_t kMavFrameBodyFrd = 12;    // MAV_FRAME_BODY_FRD
inline constexpr std::uint8_t kMavFrameLocalFrd = 20;   // MAV_FRAME_LOCAL_FRD
inline constexpr std::uint8_t kMavEstimatorVision = 2;  // MAV_ESTIMATOR_TYPE_VISION
inline constexpr std::uint8_t kMavEstimatorVio = 3;     // MAV_ESTIMATOR_TYPE_VIO
/// The 1-sigma given to the angular rates, which the navigator does not estimate (sent as 0:
/// ODOMETRY has no "unknown" value for them): 1 rad/s, far beyond a formation's relative
/// rotation rate, so a consumer that fuses them gives them no weight.
inline constexpr double kUnestimatedRateSigma_rad_per_s = 1.0;

/// MAVLink ODOMETRY (#331): its fields, in its units and orders.
struct MavlinkOdometry {
  std::uint64_t time_usec = 0;         // the solution's time (the IMU clock), microseconds
  std::uint8_t frame_id = 0;           // MAV_FRAME of the pose
  std::uint8_t child_frame_id = 0;     // MAV_FRAME of the velocity (twist)
  float x = 0, y = 0, z = 0;           // m
  std::array<float, 4> q{1, 0, 0, 0};  // w, x, y, z: the rotation from the child to the parent
  float vx = 0, vy = 0, vz = 0;        // m/s, in child_frame_id
  // rad/s: the relative rotation rate is not estimated; 0 (formation flight holds it near 0),
  // with kUnestimatedRateSigma_rad_per_s in velocity_covariance.
  float rollspeed = 0, pitchspeed = 0, yawspeed = 0;
  // Row-major upper-right triangle of the 6x6 covariance of (x, y, z, roll, pitch, yaw): the
  // first 6 entries are row 0, the next 5 row 1 (from column 1), and so on. Angles are the
  // 3-2-1 Euler angles of q, in rad.
  std::array<float, 21> pose_covariance{};
  // The same for (vx, vy, vz, rollspeed, pitchspeed, yawspeed), every entry finite (the
  // message's only "unknown" is a NaN first element, which would discard the velocity's): the
  // rates' variances kUnestimatedRateSigma_rad_per_s^2, uncorrelated.
  std::array<float, 21> velocity_covariance{};
  std::uint8_t reset_counter = 0;  // re-acquisitions (Health::reacquisitions, modulo 256)
  std::uint8_t estimator_type = kMavEstimatorVio;  // an INS aided by a camera
  std::int8_t quality = 0;  // -1 failed, 0 unknown, 1 worst .. 100 best (odometry_quality)
};

/// The 0-100 quality of a solution from its protection level and alert limit (nav::Integrity):
/// -1 when the covariance or the protection level is not finite (the estimate is lost), 0
/// before any frame was accepted (unknown), 1 (the worst) while the integrity alert is raised
/// (PL above the alert limit, or re-acquiring), else 100 (1 - PL_radial / AL) rounded, at
/// least 2: the share of the alert limit the protection level leaves free.
/// (vision_timeout_s is no longer used: the protection level grows by itself while unaided.)
std::int8_t odometry_quality(const Solution& s, double vision_timeout_s);

/// The solution as an ODOMETRY message. kTankerFromReceiver: frame_id MAV_FRAME_BODY_FRD (or
/// MAV_FRAME_LOCAL_NED for ParentAxes::kLocalNed), child_frame_id MAV_FRAME_BODY_FRD, velocity
/// the tanker's relative to the receiver in W. kReceiverFromTanker: frame_id
/// MAV_FRAME_LOCAL_FRD (the tanker's body frame), child MAV_FRAME_BODY_FRD (the receiver's),
/// velocity the receiver's relative to the tanker in its own body frame.
MavlinkOdometry to_mavlink_odometry(const Solution& s, OdometrySubject subject,
                                    ParentAxes axes = ParentAxes::kBodyFrd,
                                    double vision_timeout_s = 3.0);

/// ROS geometry_msgs/PoseWithCovarianceStamped: std_msgs/Header (stamp, frame_id) and the
/// pose. The message has no child frame: the pose is of the frame its subject names (see
/// to_ros_pose).
struct RosPoseWithCovarianceStamped {
  std::int32_t stamp_sec = 0;       // the solution's time (the IMU clock): whole seconds
  std::uint32_t stamp_nanosec = 0;  // and nanoseconds, 0 .. 999999999
  std::string frame_id;             // the parent frame
  double position[3] = {0, 0, 0};
  double orientation[4] = {0, 0, 0, 1};  // x, y, z, w: the rotation from child to parent
  // Row-major 6x6 of (x, y, z, rotation about X, rotation about Y, rotation about Z), the
  // rotations small angles about the parent's fixed axes.
  double covariance[36] = {};
};

/// ROS body axes (REP 103: x forward, y left, z up) or the aerospace ones as estimated.
enum class RosAxes : std::uint8_t { kFlu, kFrd };

/// The solution as a PoseWithCovarianceStamped. kTankerFromReceiver: the tanker's pose in the
/// receiver body frame (frame_id "receiver_<axes>"); kReceiverFromTanker: the receiver's in
/// the tanker's ("tanker_<axes>"). kFlu turns both frames' y and z axes (REP 103); kFrd keeps
/// the FRD axes.
RosPoseWithCovarianceStamped to_ros_pose(const Solution& s, OdometrySubject subject,
                                         RosAxes axes = RosAxes::kFlu);

/// One CSV line per message (fields in the messages' order, arrays expanded: q_w..q_z,
/// pose_covariance_0..20, ...; the ROS header as stamp_sec, stamp_nanosec, frame_id; numbers
/// "%.9g" for floats, "%.17g" for doubles), and the header.
std::string csv_header(const MavlinkOdometry&);
std::string csv_line(const MavlinkOdometry& m);
std::string csv_header(const RosPoseWithCovarianceStamped&);
std::string csv_line(const RosPoseWithCovarianceStamped& r);

}  // namespace prenav::nav
