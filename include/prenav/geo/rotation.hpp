#pragma once
// Rotations: skew matrices, the SO(3) exponential/logarithm, DCM <-> quaternion <-> Euler.
//
// Conventions (as the thesis, section 2.4): C_a_b maps a vector resolved in frame a into
// frame b, r_b = C_a_b * r_a (2.31). Euler angles are roll phi, pitch theta, yaw psi of the
// aerospace 3-2-1 sequence: C_b_n = Rz(psi) Ry(theta) Rx(phi).
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace prenav::geo {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

/// (v x): the matrix with skew(v) * w == v.cross(w).
Mat3 skew(const Vec3& v);

/// Rotation matrix exp([phi x]) of a rotation vector phi (rad), exact (Rodrigues), with a
/// series for small angles so it stays accurate to machine precision near zero.
Mat3 exp_so3(const Vec3& phi);

/// Rotation vector phi with exp_so3(phi) == C, |phi| <= pi; accurate near 0 and near pi.
Vec3 log_so3(const Mat3& C);

/// Euler angles (roll, pitch, yaw) in rad of the 3-2-1 sequence to the DCM C_b_n.
Mat3 euler_to_dcm(const Vec3& rpy_rad);

/// DCM C_b_n to (roll, pitch, yaw) in rad; yaw in (-pi, pi], pitch in [-pi/2, pi/2].
Vec3 dcm_to_euler(const Mat3& C_b_n);

/// Unit quaternion (Hamilton, active) of a DCM, and back; q and -q map to the same DCM.
Quat dcm_to_quat(const Mat3& C);
Mat3 quat_to_dcm(const Quat& q);

/// Re-orthonormalise a DCM that has picked up rounding drift (nearest rotation, SVD).
Mat3 orthonormalize(const Mat3& C);

}  // namespace prenav::geo
