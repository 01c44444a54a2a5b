#include <prenav/geo/rotation.hpp>
#include <prenav/geo/units.hpp>

#include <Eigen/SVD>

#include <cmath>

using prenav::geo::kPi;

namespace prenav::geo {

Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0.0, -v.z(), v.y(),  //
      v.z(), 0.0, -v.x(),   //
      -v.y(), v.x(), 0.0;
  return S;
}

Mat3 exp_so3(const Vec3& phi) {
  const double theta2 = phi.squaredNorm();
  const Mat3 S = skew(phi);
  double a = 0.0;  // sin(theta)/theta
  double b = 0.0;  // (1 - cos(theta))/theta^2
  if (theta2 < 1e-8) {
    // Taylor series: the truncation error is below 1e-17 for theta < 1e-4.
    a = 1.0 - theta2 / 6.0 + theta2 * theta2 / 120.0;
    b = 0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0;
  } else {
    const double theta = std::sqrt(theta2);
    a = std::sin(theta) / theta;
    // 2 sin^2(theta/2) avoids the cancellation of 1 - cos(theta) at small angles.
    const double s = std::sin(0.5 * theta);
    b = 2.0 * s * s / theta2;
  }
  return Mat3::Identity() + a * S + b * S * S;
}

Vec3 log_so3(const Mat3& C) {
  // Angle from the trace (clamped against rounding), axis from the antisymmetric part.
  const double cos_theta = std::clamp(0.5 * (C.trace() - 1.0), -1.0, 1.0);
  const Vec3 w(C(2, 1) - C(1, 2), C(0, 2) - C(2, 0), C(1, 0) - C(0, 1));  // 2 sin(theta) axis
  const double sin_theta = 0.5 * w.norm();
  const double theta = std::atan2(sin_theta, cos_theta);
  if (theta < 1e-5) {
    // theta/sin(theta) = 1 + theta^2/6 + O(theta^4).
    return 0.5 * (1.0 + theta * theta / 6.0) * w;
  }
  if (theta < kPi - 1e-3) {
    return 0.5 * theta / sin_theta * w;
  }
  // Near pi the antisymmetric part vanishes: take the axis from the symmetric part,
  // C + C^T = 2 cos(theta) I + 2 (1 - cos(theta)) a a^T, using its largest diagonal entry.
  const Mat3 B = 0.5 * (C + C.transpose()) - cos_theta * Mat3::Identity();
  int k = 0;
  B.diagonal().maxCoeff(&k);
  Vec3 axis = B.col(k) / std::sqrt(B(k, k));
  axis.normalize();
  // Fix the sign so the axis agrees with the (small) antisymmetric part when it has one.
  if (axis.dot(w) < 0.0) {
    axis = -axis;
  }
  return theta * axis;
}

Mat3 euler_to_dcm(const Vec3& rpy_rad) {
  const double cr = std::cos(rpy_rad.x());
  const double sr = std::sin(rpy_rad.x());
  const double cp = std::cos(rpy_rad.y());
  const double sp = std::sin(rpy_rad.y());
  const double cy = std::cos(rpy_rad.z());
  const double sy = std::sin(rpy_rad.z());
  Mat3 C_b_n;
  C_b_n << cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy,  //
      cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy,       //
      -sp, sr * cp, cr * cp;
  return C_b_n;
}

Vec3 dcm_to_euler(const Mat3& C_b_n) {
  const double roll = std::atan2(C_b_n(2, 1), C_b_n(2, 2));
  const double pitch = -std::asin(std::clamp(C_b_n(2, 0), -1.0, 1.0));
  const double yaw = std::atan2(C_b_n(1, 0), C_b_n(0, 0));
  return Vec3(roll, pitch, yaw);
}

Quat dcm_to_quat(const Mat3& C) {
  Quat q(C);
  q.normalize();
  return q;
}

Mat3 quat_to_dcm(const Quat& q) { return q.normalized().toRotationMatrix(); }

Mat3 orthonormalize(const Mat3& C) {
  const Eigen::JacobiSVD<Mat3> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0.0) {
    Mat3 U = svd.matrixU();
    U.col(2) = -U.col(2);
    R = U * svd.matrixV().transpose();
  }
  return R;
}

}  // namespace prenav::geo
