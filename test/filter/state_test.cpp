// Error-state maps, camera mount and the analytical measurement Jacobian of the EKF.
#include <prenav/filter/state.hpp>
#include <prenav/geo/earth.hpp>
#include <prenav/geo/units.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

using prenav::geo::kDegToRad;

namespace prenav::filter {
namespace {

// A pre-contact-like geometry with every angle non-zero, so no Jacobian block hides behind a
// symmetry: wing rolled/pitched/yawed, lead 58 m ahead and 11 m above with its own attitude.
NominalState example_state() {
  NominalState x;
  const geo::Lla lla{39.78 * kDegToRad, -84.05 * kDegToRad, 7620.0};
  const Mat3 C_n_e = geo::C_n_e(lla.lat_rad, lla.lon_rad);
  x.wing.t_s = 12.0;
  x.wing.p_eb_e = geo::lla_to_ecef(lla);
  x.wing.C_b_e = C_n_e * geo::euler_to_dcm(Vec3(5.0, 3.0, 40.0) * kDegToRad);
  x.wing.v_eb_e = x.wing.C_b_e * Vec3(200.0, 1.0, -0.5);
  x.accel_bias_b = Vec3(0.01, -0.02, 0.005);
  x.gyro_bias_b = Vec3(1e-6, -2e-6, 3e-6);
  x.lead.t_s = 12.0;
  x.lead.p_L_e = x.wing.p_eb_e + x.wing.C_b_e * Vec3(57.6, 0.4, -11.3);
  x.lead.rpy_rad = Vec3(2.0, 1.0, 42.0) * kDegToRad;
  x.lead.v_L_L = Vec3(200.5, 0.3, -0.2);
  return x;
}

// Per-state finite-difference steps: large enough that rounding in ECEF coordinates (~1e-9 m)
// stays below 1e-7 of the signal, small enough that truncation (~step^2 / 6 relative for the
// angles) is below 1e-8; positions enter (2.42) linearly, so 1 m costs no truncation.
Vec24 fd_steps() {
  Vec24 h;
  h << Vec3::Constant(1.0), Vec3::Constant(0.1), Vec3::Constant(1e-4), Vec3::Constant(1e-2),
      Vec3::Constant(1e-4), Vec3::Constant(1.0), Vec3::Constant(0.1), Vec3::Constant(1e-4);
  return h;
}

// Central differences of a 6-vector function of dx.
Mat6x24 numerical_jacobian(const std::function<Vec6(const Vec24&)>& f) {
  const Vec24 h = fd_steps();
  Mat6x24 J;
  for (int j = 0; j < kStateDim; ++j) {
    Vec24 d = Vec24::Zero();
    d[j] = h[j];
    J.col(j) = (f(d) - f(-d)) / (2.0 * h[j]);
  }
  return J;
}

// Column-wise relative error; columns the function does not depend on must be zero exactly
// (nothing of velocity or biases enters the pose).
void expect_jacobians_match(const Mat6x24& analytic, const Mat6x24& numeric) {
  for (int j = 0; j < kStateDim; ++j) {
    const double norm = analytic.col(j).norm();
    const double err = (numeric.col(j) - analytic.col(j)).norm();
    if (norm == 0.0) {
      EXPECT_LT(numeric.col(j).norm(), 1e-14) << "column " << j;
    } else {
      EXPECT_LT(err / norm, 1e-6) << "column " << j << " |H_j| = " << norm;
    }
  }
}

TEST(FilterState, BoxplusBoxminusAreExactInverses) {
  const NominalState x = example_state();
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n;
  Vec24 sigma;
  sigma << Vec3::Constant(5.0), Vec3::Constant(0.1), Vec3::Constant(0.05), Vec3::Constant(0.01),
      Vec3::Constant(1e-5), Vec3::Constant(5.0), Vec3::Constant(0.1), Vec3::Constant(0.05);
  for (int k = 0; k < 20; ++k) {
    Vec24 dx;
    for (int i = 0; i < kStateDim; ++i) dx[i] = sigma[i] * n(rng);
    const Vec24 back = boxminus(boxplus(x, dx), x);
    // Rounding only: ECEF positions of 6.4e6 m carry ~1e-9 m.
    for (int i = 0; i < kStateDim; ++i) EXPECT_NEAR(back[i], dx[i], 1e-8 * sigma[i]) << i;
  }
}

TEST(FilterState, MeasurementIsThePoseOfTheLeadInTheCamera) {
  // (2.42)-(2.43) against a direct construction: the lead's origin and axes seen from the
  // camera centre.
  const NominalState x = example_state();
  const CameraMount cam =
      CameraMount::from_boresight_rpy(Vec3(5.0, 0.2, 0.3), Vec3(1.0, 28.0, -2.0) * kDegToRad);
  const geo::RelativePose z = relative_pose(x.wing, x.lead, cam);
  const Vec3 p_cam_e = x.wing.p_eb_e + x.wing.C_b_e * cam.p_c_W_m;
  const Mat3 C_c_e = x.wing.C_b_e * cam.C_W_c.transpose();
  EXPECT_LT((z.s_c - C_c_e.transpose() * (x.lead.p_L_e - p_cam_e)).norm(), 1e-9);
  EXPECT_LT((z.C_L_c - C_c_e.transpose() * x.lead.C_L_e()).norm(), 1e-14);
}

TEST(FilterState, BoresightProjectsToThePrincipalPoint) {
  // The default mount: optical axis pitched up 28 deg. A point on it (forward and up, body z
  // being down) has zero camera x and y, i.e. it projects to the principal point; camera x is
  // the body's right wing, camera y points down-and-forward.
  const Vec3 lever(5.0, 0.0, 0.3);
  const CameraMount cam = CameraMount::from_boresight_rpy(lever, Vec3(0.0, 28.0, 0.0) * kDegToRad);
  const Vec3 boresight_W(std::cos(28.0 * kDegToRad), 0.0, -std::sin(28.0 * kDegToRad));
  const Vec3 s_c = cam.C_W_c * (lever + 80.0 * boresight_W - lever);
  EXPECT_NEAR(s_c.x(), 0.0, 1e-12);
  EXPECT_NEAR(s_c.y(), 0.0, 1e-12);
  EXPECT_NEAR(s_c.z(), 80.0, 1e-12);
  EXPECT_LT((cam.C_W_c * Vec3(0.0, 1.0, 0.0) - Vec3(1.0, 0.0, 0.0)).norm(), 1e-15);
  const Vec3 cam_y_W = cam.C_W_c.transpose() * Vec3(0.0, 1.0, 0.0);
  EXPECT_GT(cam_y_W.z(), 0.0);                       // down
  EXPECT_GT(cam_y_W.x(), 0.0);                       // and forward (the axis is tilted up)
  EXPECT_NEAR(cam.C_W_c.determinant(), 1.0, 1e-15);  // right-handed
}

TEST(FilterState, MeasurementJacobianMatchesNumericalDifferentiation) {
  const NominalState x = example_state();
  const CameraMount cam =
      CameraMount::from_boresight_rpy(Vec3(5.0, 0.2, 0.3), Vec3(1.0, 28.0, -2.0) * kDegToRad);
  const geo::RelativePose z0 = relative_pose(x.wing, x.lead, cam);
  const Mat6x24 numeric = numerical_jacobian([&](const Vec24& dx) {
    const NominalState y = boxplus(x, dx);
    return relative_pose(y.wing, y.lead, cam).boxminus(z0);
  });
  expect_jacobians_match(measurement_jacobian(x, cam), numeric);
}

TEST(FilterState, RelativeSolutionJacobiansMatchNumericalDifferentiation) {
  const NominalState x = example_state();
  const RelativeNavSolution s0 = relative_solution(x);
  const Mat6x24 num_W = numerical_jacobian(
      [&](const Vec24& dx) { return relative_error_W(relative_solution(boxplus(x, dx)), s0); });
  expect_jacobians_match(relative_jacobian_W(x), num_W);
  const Mat6x24 num_n = numerical_jacobian([&](const Vec24& dx) {
    const RelativeNavSolution s = relative_solution(boxplus(x, dx));
    Vec6 e;
    e.head<3>() = s.p_LW_n_m - s0.p_LW_n_m;
    e.tail<3>() = geo::log_so3(s.C_L_n * s0.C_L_n.transpose());
    return e;
  });
  expect_jacobians_match(relative_jacobian_n(x), num_n);
}

TEST(FilterState, RelativeVelocityJacobianMatchesNumericalDifferentiation) {
  // v_LW_W = C_e_W (v_L_e - v_W_e), as a 6-vector with zeros below (the checks' shape).
  const NominalState x = example_state();
  const Vec3 v0 = relative_velocity_W(x);
  EXPECT_LT((v0 - x.wing.C_b_e.transpose() * (x.lead.v_L_e() - x.wing.v_eb_e)).norm(), 1e-12);
  const Mat6x24 num = numerical_jacobian([&](const Vec24& dx) {
    Vec6 e = Vec6::Zero();
    e.head<3>() = relative_velocity_W(boxplus(x, dx)) - v0;
    return e;
  });
  const Eigen::Matrix<double, 3, kStateDim> J = relative_velocity_jacobian_W(x);
  // Relative 1e-6 as the other Jacobians, plus the rounding of the differences of a 200 m/s
  // velocity over the steps: |v| eps / h = 200 x 2.2e-16 / 1 m ~ 4e-14 (the lead-position
  // columns are 3e-10: the NED frame turning with the lead's position).
  for (int j = 0; j < kStateDim; ++j) {
    const double err = (num.col(j).head<3>() - J.col(j)).norm();
    EXPECT_LE(err, 1e-6 * J.col(j).norm() + 200.0 * 2.2e-16 / fd_steps()[j] * 4.0)
        << "column " << j;
  }
}

}  // namespace
}  // namespace prenav::filter
