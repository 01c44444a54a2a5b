#pragma once
// The pose of the lead (tanker) body frame L as the wing's camera c sees it: the quantity the
// renderer draws, the image update measures and the EKF's measurement model (2.42)-(2.43)
// predicts.
//
// Camera frame c: the computer-vision convention, x right, y down, z along the optical axis
// (right-handed; the thesis's figure 2.3 text, "x down, y right", would be left-handed with z
// forward). Lead body frame L: x forward, y right, z down, origin at the model's reference
// point.
//
// Perturbations, used by the image update's search and the EKF alike, are 6-vectors
// delta = [ds_c (m); dphi_c (rad)]: s_c = s_bar_c + ds_c and C_L_c = exp([dphi_c x]) C_bar_L_c
// (a small rotation of the lead about the camera axes).
#include <prenav/geo/rotation.hpp>

#include <Eigen/Core>

namespace prenav::geo {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

struct RelativePose {
  Vec3 s_c = Vec3::Zero();        // position of the lead's origin, resolved in c (m) (2.42)
  Mat3 C_L_c = Mat3::Identity();  // lead body -> camera (2.43)

  /// This pose moved by delta = [ds_c; dphi_c].
  RelativePose boxplus(const Vec6& delta) const {
    return RelativePose{s_c + delta.head<3>(), exp_so3(delta.tail<3>()) * C_L_c};
  }
  /// The delta that moves `reference` onto this pose: reference.boxplus(d) == *this.
  Vec6 boxminus(const RelativePose& reference) const {
    Vec6 d;
    d.head<3>() = s_c - reference.s_c;
    d.tail<3>() = log_so3(C_L_c * reference.C_L_c.transpose());
    return d;
  }
};

/// How many consider parameters a measurement can depend on, and which (the filter carries
/// them as Schmidt-Kalman consider parameters, filter::ConsiderConfig).
inline constexpr int kConsiderDim = 14;
using Mat6xC = Eigen::Matrix<double, 6, kConsiderDim>;
namespace cx {
inline constexpr int kBoresight = 0;       // camera mount rotation error, camera axes (rad)
inline constexpr int kFocal = 3;           // focal length scale error fx, fy (fraction)
inline constexpr int kPrincipalPoint = 4;  // principal point error cx, cy (full-resolution px)
inline constexpr int kDistortion = 6;      // distortion calibration error (fraction of it)
inline constexpr int kModelScale = 7;      // the tanker is (1 + e) times its model (fraction)
inline constexpr int kPoseBias = 8;        // what the model's shape leaves: a pose bias of the
                                           // measurement [m m m rad rad rad], Gauss-Markov
}  // namespace cx

/// A relative-pose measurement (from the image update, or a synthetic pose sensor) with its
/// 6x6 covariance R in the perturbation coordinates above.
struct RelativePoseMeasurement {
  double t_s = 0.0;
  RelativePose pose;
  Mat6 R = Mat6::Identity();
  // Sensitivity to the filter's consider parameters (filter/state.hpp, cx::): z = h(x) +
  // B c + v with v ~ N(0, R). Zero: the measurement does not depend on them.
  Mat6xC B = Mat6xC::Zero();
};

}  // namespace prenav::geo
