#include <prenav/geo/rotation.hpp>
#include <prenav/geo/units.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using prenav::geo::kPi;

namespace prenav::geo {
namespace {

Vec3 random_vec(std::mt19937_64& rng, double scale) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  return scale * Vec3(u(rng), u(rng), u(rng));
}

TEST(Rotation, SkewIsTheCrossProduct) {
  const Vec3 a(0.3, -1.2, 2.0);
  const Vec3 b(-0.7, 0.4, 1.1);
  EXPECT_NEAR((skew(a) * b - a.cross(b)).norm(), 0.0, 1e-15);
}

TEST(Rotation, ExpMatchesEigenAngleAxis) {
  std::mt19937_64 rng(7);
  for (int i = 0; i < 1000; ++i) {
    const Vec3 phi = random_vec(rng, 3.0);
    const Mat3 ref = Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix();
    EXPECT_NEAR((exp_so3(phi) - ref).norm(), 0.0, 1e-14);
  }
}

TEST(Rotation, ExpLogRoundTripIncludingSmallAndNearPi) {
  std::mt19937_64 rng(11);
  for (double scale : {1e-12, 1e-7, 1e-3, 0.5, 2.0}) {
    for (int i = 0; i < 200; ++i) {
      const Vec3 phi = random_vec(rng, scale);
      // Relative accuracy near zero: a rotation vector of 1e-12 rad comes back to ~1e-28.
      EXPECT_NEAR((log_so3(exp_so3(phi)) - phi).norm(), 0.0,
                  1e-14 * std::max(1.0, scale) * std::min(1.0, scale * 1e3))
          << scale;
    }
  }
  for (int i = 0; i < 200; ++i) {
    Vec3 axis = random_vec(rng, 1.0).normalized();
    const Vec3 phi = (kPi - 1e-6 * (i % 5)) * axis;
    const Vec3 back = log_so3(exp_so3(phi));
    // Near pi the logarithm is ill-conditioned: an O(eps) change of C moves phi by
    // O(sqrt(eps)); compare the rotations, which is what matters.
    EXPECT_NEAR((exp_so3(back) - exp_so3(phi)).norm(), 0.0, 1e-12);
    EXPECT_LE(back.norm(), kPi + 1e-12);
  }
}

TEST(Rotation, EulerConventionIsAerospace321) {
  const double r = 0.1;
  const double p = -0.2;
  const double y = 2.5;
  const Mat3 Rx = Eigen::AngleAxisd(r, Vec3::UnitX()).toRotationMatrix();
  const Mat3 Ry = Eigen::AngleAxisd(p, Vec3::UnitY()).toRotationMatrix();
  const Mat3 Rz = Eigen::AngleAxisd(y, Vec3::UnitZ()).toRotationMatrix();
  EXPECT_NEAR((euler_to_dcm(Vec3(r, p, y)) - Rz * Ry * Rx).norm(), 0.0, 1e-15);
  // A positive pitch raises the nose: body x gets a negative (up) NED down component.
  EXPECT_LT(euler_to_dcm(Vec3(0, 0.1, 0)).col(0).z(), 0.0);
}

TEST(Rotation, EulerRoundTrip) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 1000; ++i) {
    const Vec3 rpy(kPi * u(rng), 1.5 * u(rng), kPi * u(rng));
    EXPECT_NEAR((dcm_to_euler(euler_to_dcm(rpy)) - rpy).norm(), 0.0, 1e-12);
  }
}

TEST(Rotation, QuaternionRoundTrip) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < 1000; ++i) {
    const Mat3 C = exp_so3(random_vec(rng, 3.0));
    EXPECT_NEAR((quat_to_dcm(dcm_to_quat(C)) - C).norm(), 0.0, 1e-14);
  }
}

TEST(Rotation, OrthonormalizeRemovesDrift) {
  std::mt19937_64 rng(9);
  const Mat3 C = exp_so3(random_vec(rng, 1.0));
  const Mat3 drifted = C + 1e-6 * Mat3::Random();
  const Mat3 R = orthonormalize(drifted);
  EXPECT_NEAR((R.transpose() * R - Mat3::Identity()).norm(), 0.0, 1e-14);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
  EXPECT_LT((R - C).norm(), 1e-5);
}

}  // namespace
}  // namespace prenav::geo
