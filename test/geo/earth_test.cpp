#include <prenav/geo/earth.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/geo/wgs84.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using prenav::geo::kDegToRad;
using prenav::geo::kPi;

namespace prenav::geo {
namespace {

TEST(Earth, LlaEcefRoundTripOverTheGlobe) {
  // The requirement is 1e-6 m; the closed forms are exact, so what remains is double
  // rounding at Earth radius (~1e-9 m per operation).
  std::mt19937_64 rng(20090301);
  std::uniform_real_distribution<double> lat(-kPi / 2, kPi / 2);
  std::uniform_real_distribution<double> lon(-kPi, kPi);
  std::uniform_real_distribution<double> h(-1000.0, 100000.0);
  double worst_m = 0.0;
  for (int i = 0; i < 20000; ++i) {
    const Lla lla{lat(rng), lon(rng), h(rng)};
    const Vec3 p = lla_to_ecef(lla);
    const Vec3 back = lla_to_ecef(ecef_to_lla(p));
    worst_m = std::max(worst_m, (back - p).norm());
  }
  // Poles and equator exactly.
  for (double la : {-kPi / 2, 0.0, kPi / 2}) {
    const Lla lla{la, 0.3, 500.0};
    const Vec3 p = lla_to_ecef(lla);
    worst_m = std::max(worst_m, (lla_to_ecef(ecef_to_lla(p)) - p).norm());
  }
  EXPECT_LT(worst_m, 1e-6);
}

TEST(Earth, KnownEcefPoint) {
  // On the equator at the prime meridian, zero height: x = a.
  const Vec3 p = lla_to_ecef(Lla{0.0, 0.0, 0.0});
  EXPECT_NEAR(p.x(), wgs84::a_m, 1e-9);
  EXPECT_NEAR(p.y(), 0.0, 1e-9);
  EXPECT_NEAR(p.z(), 0.0, 1e-9);
  // At the north pole: z = b.
  EXPECT_NEAR(lla_to_ecef(Lla{kPi / 2, 0.0, 0.0}).z(), wgs84::b_m, 1e-6);
}

TEST(Earth, NormalGravityMatchesWgs84AtEquatorAndPole) {
  // Somigliana's formula reproduces the defining values; the closed-form J2 field with the
  // centrifugal term (2.34), evaluated on the ellipsoid, must match them within 1e-5 m/s^2.
  EXPECT_NEAR(normal_gravity_m_per_s2(0.0), wgs84::gamma_equator_m_per_s2, 1e-10);
  EXPECT_NEAR(normal_gravity_m_per_s2(kPi / 2), wgs84::gamma_pole_m_per_s2, 1e-10);
  const double g_eq = gravity_e(lla_to_ecef(Lla{0.0, 0.4, 0.0})).norm();
  const double g_pole = gravity_e(lla_to_ecef(Lla{kPi / 2, 0.0, 0.0})).norm();
  EXPECT_NEAR(g_eq, wgs84::gamma_equator_m_per_s2, 1e-5);
  EXPECT_NEAR(g_pole, wgs84::gamma_pole_m_per_s2, 1e-5);
}

TEST(Earth, GravityIsAlongTheEllipsoidNormal) {
  // Normal gravity is perpendicular to the ellipsoid: its north component in NED is only the
  // J2 model's residual deflection (< 1e-5 m/s^2 at the surface).
  for (double lat_deg : {-60.0, -20.0, 10.0, 45.0, 80.0}) {
    const double lat = lat_deg * kDegToRad;
    const Vec3 g_n = C_e_n(lat, 1.0) * gravity_e(lla_to_ecef(Lla{lat, 1.0, 0.0}));
    EXPECT_NEAR(g_n.x(), 0.0, 1e-5) << lat_deg;
    EXPECT_NEAR(g_n.y(), 0.0, 1e-12) << lat_deg;
    EXPECT_NEAR(g_n.z(), normal_gravity_m_per_s2(lat), 1e-5) << lat_deg;
  }
}

TEST(Earth, NedFrameAxes) {
  const double lat = 0.6;
  const double lon = -1.3;
  const Mat3 C = C_n_e(lat, lon);
  EXPECT_NEAR((C.transpose() * C - Mat3::Identity()).norm(), 0.0, 1e-15);
  EXPECT_NEAR(C.determinant(), 1.0, 1e-15);
  // Down is minus the ellipsoid normal, i.e. along -d p / d h.
  const Vec3 up = lla_to_ecef(Lla{lat, lon, 1.0}) - lla_to_ecef(Lla{lat, lon, 0.0});
  EXPECT_NEAR((C.col(2) + up.normalized()).norm(), 0.0, 1e-9);
  // North is d p / d lat scaled by the meridian radius; East by the transverse radius.
  const double d = 1e-7;
  const Vec3 dn =
      (lla_to_ecef(Lla{lat + d, lon, 0.0}) - lla_to_ecef(Lla{lat - d, lon, 0.0})) / (2 * d);
  EXPECT_NEAR(dn.norm(), meridian_radius_m(lat), 1e-2);
  EXPECT_NEAR((dn.normalized() - C.col(0)).norm(), 0.0, 1e-8);
  const Vec3 de =
      (lla_to_ecef(Lla{lat, lon + d, 0.0}) - lla_to_ecef(Lla{lat, lon - d, 0.0})) / (2 * d);
  EXPECT_NEAR(de.norm(), transverse_radius_m(lat) * std::cos(lat), 1e-2);
  EXPECT_NEAR((de.normalized() - C.col(1)).norm(), 0.0, 1e-8);
}

TEST(Earth, GravityGradientMatchesRadialTheory) {
  // For a point mass the radial gradient is 2 GM/r^3 (~3.1e-6 /s^2 at the surface); J2 and the
  // centrifugal term change it by < 1%.
  const Vec3 p = lla_to_ecef(Lla{0.5, 0.2, 8000.0});
  const Mat3 G = gravity_gradient_e(p);
  const Vec3 r = p.normalized();
  const double radial = r.dot(G * r);
  const double expected = 2.0 * wgs84::GM_m3_per_s2 / std::pow(p.norm(), 3);
  EXPECT_NEAR(radial, expected, 0.01 * expected);
  EXPECT_NEAR((G - G.transpose()).norm(), 0.0, 1e-12);  // a gradient of a potential
}

}  // namespace
}  // namespace prenav::geo
