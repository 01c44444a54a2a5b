#pragma once
// The strapdown navigation state, resolved in ECEF as the mechanization (2.32)-(2.36).
#include <Eigen/Core>

namespace prenav::ins {

struct NavState {
  double t_s = 0.0;
  Eigen::Matrix3d C_b_e = Eigen::Matrix3d::Identity();  // body -> ECEF attitude
  Eigen::Vector3d v_eb_e = Eigen::Vector3d::Zero();     // velocity of b w.r.t. e, in e (m/s)
  Eigen::Vector3d p_eb_e = Eigen::Vector3d::Zero();     // position of b w.r.t. e, in e (m)
};

}  // namespace prenav::ins
