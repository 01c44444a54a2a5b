#include <prenav/geo/earth.hpp>
#include <prenav/geo/wgs84.hpp>

#include <cmath>

namespace prenav::geo {

using namespace wgs84;  // NOLINT(google-build-using-namespace): constants only

Vec3 lla_to_ecef(const Lla& lla) {
  const double sl = std::sin(lla.lat_rad);
  const double cl = std::cos(lla.lat_rad);
  const double R_E = transverse_radius_m(lla.lat_rad);
  return Vec3((R_E + lla.h_m) * cl * std::cos(lla.lon_rad),
              (R_E + lla.h_m) * cl * std::sin(lla.lon_rad), (R_E * (1.0 - e2) + lla.h_m) * sl);
}

Lla ecef_to_lla(const Vec3& p_e) {
  const double x = p_e.x();
  const double y = p_e.y();
  const double z = p_e.z();
  const double p = std::hypot(x, y);
  Lla lla;
  lla.lon_rad = std::atan2(y, x);
  // Bowring's parametric-latitude start, then Newton-like fixed-point iterations on the
  // geodetic latitude; three iterations reach machine precision for |h| < 1e4 km, the loop
  // stops as soon as the latitude stops changing.
  const double beta0 = std::atan2(z * a_m, p * b_m);
  double lat = std::atan2(z + ep2 * b_m * std::pow(std::sin(beta0), 3),
                          p - e2 * a_m * std::pow(std::cos(beta0), 3));
  for (int i = 0; i < 10; ++i) {
    const double beta = std::atan2((1.0 - f) * std::sin(lat), std::cos(lat));
    const double next = std::atan2(z + ep2 * b_m * std::pow(std::sin(beta), 3),
                                   p - e2 * a_m * std::pow(std::cos(beta), 3));
    const bool converged = std::abs(next - lat) < 1e-15;
    lat = next;
    if (converged) {
      break;
    }
  }
  lla.lat_rad = lat;
  const double sl = std::sin(lat);
  const double cl = std::cos(lat);
  const double R_E = transverse_radius_m(lat);
  // Height along the normal, the form that stays well conditioned at every latitude.
  lla.h_m = p * cl + z * sl - a_m * a_m / R_E;
  return lla;
}

Mat3 C_n_e(double lat_rad, double lon_rad) {
  const double sl = std::sin(lat_rad);
  const double cl = std::cos(lat_rad);
  const double so = std::sin(lon_rad);
  const double co = std::cos(lon_rad);
  // Columns: north, east, down unit vectors resolved in ECEF.
  Mat3 C;
  C << -sl * co, -so, -cl * co,  //
      -sl * so, co, -cl * so,    //
      cl, 0.0, -sl;
  return C;
}

double meridian_radius_m(double lat_rad) {
  const double s = std::sin(lat_rad);
  const double d = 1.0 - e2 * s * s;
  return a_m * (1.0 - e2) / (d * std::sqrt(d));
}

double transverse_radius_m(double lat_rad) {
  const double s = std::sin(lat_rad);
  return a_m / std::sqrt(1.0 - e2 * s * s);
}

Vec3 omega_ie_e() { return Vec3(0.0, 0.0, omega_ie_rad_per_s); }

double normal_gravity_m_per_s2(double lat_rad) {
  // Somigliana's closed formula (NIMA TR8350.2 eq. 4-1).
  const double s2 = std::sin(lat_rad) * std::sin(lat_rad);
  const double k = (b_m * gamma_pole_m_per_s2) / (a_m * gamma_equator_m_per_s2) - 1.0;
  return gamma_equator_m_per_s2 * (1.0 + k * s2) / std::sqrt(1.0 - e2 * s2);
}

Vec3 gravity_e(const Vec3& p_eb_e) {
  // The exact normal gravity of the WGS-84 ellipsoid (gravitation plus centrifugal, i.e. g_b_e
  // of (2.34)), closed form in ellipsoidal-harmonic coordinates (u, beta, lambda) after
  // NIMA TR8350.2 eqs. 4-2 to 4-7 (Heiskanen & Moritz 2-126). A truncated J2 series misses
  // the Somigliana surface values by ~5e-5 m/s^2; this form has no truncation error.
  const double E = std::sqrt(a_m * a_m - b_m * b_m);  // linear eccentricity
  const double E2 = E * E;
  const double x = p_eb_e.x();
  const double y = p_eb_e.y();
  const double z = p_eb_e.z();
  const double r2 = p_eb_e.squaredNorm();
  const double rho = std::hypot(x, y);
  const double d = r2 - E2;
  const double u2 = 0.5 * d * (1.0 + std::sqrt(1.0 + 4.0 * E2 * z * z / (d * d)));
  const double u = std::sqrt(u2);
  const double sqrt_u2E2 = std::sqrt(u2 + E2);
  const double beta = std::atan2(z * sqrt_u2E2, u * rho);
  const double sb = std::sin(beta);
  const double cb = std::cos(beta);
  const double lambda = std::atan2(y, x);
  const double w = std::sqrt((u2 + E2 * sb * sb) / (u2 + E2));
  const double q = 0.5 * ((1.0 + 3.0 * u2 / E2) * std::atan(E / u) - 3.0 * u / E);
  const double q0 = 0.5 * ((1.0 + 3.0 * b_m * b_m / E2) * std::atan(E / b_m) - 3.0 * b_m / E);
  const double q_prime = 3.0 * (1.0 + u2 / E2) * (1.0 - u / E * std::atan(E / u)) - 1.0;
  const double om2 = omega_ie_rad_per_s * omega_ie_rad_per_s;
  const double gamma_u =
      -1.0 / w *
      (GM_m3_per_s2 / (u2 + E2) +
       om2 * a_m * a_m * E / (u2 + E2) * (q_prime / q0) * (0.5 * sb * sb - 1.0 / 6.0) -
       om2 * u * cb * cb);
  // The leading minus sign matters: without it the field has a curl, which the gravity-
  // gradient test catches (g must be the gradient of a potential, so its Jacobian is
  // symmetric).
  const double gamma_beta =
      -1.0 / w * (-om2 * a_m * a_m / sqrt_u2E2 * (q / q0) + om2 * sqrt_u2E2) * sb * cb;
  const double cl = std::cos(lambda);
  const double sl = std::sin(lambda);
  const double k = u / (w * sqrt_u2E2);
  return Vec3(k * cb * cl * gamma_u - sb * cl / w * gamma_beta,
              k * cb * sl * gamma_u - sb * sl / w * gamma_beta,
              sb / w * gamma_u + k * cb * gamma_beta);
}

Vec3 gravitation_e(const Vec3& p_eb_e) {
  const Vec3 w = omega_ie_e();
  return gravity_e(p_eb_e) + w.cross(w.cross(p_eb_e));  // (2.34) solved for gamma_ib_e
}

Mat3 gravity_gradient_e(const Vec3& p_eb_e) {
  // Central differences of the closed form. The field varies on the scale of the Earth's
  // radius, so a 100 m step has truncation error ~ |d3g/dp3| h^2 ~ 1e-15 /s^2 while keeping
  // the rounding of the ~6e6 m coordinates (~1e-13 m/s^2 in g) small after division by 2h.
  constexpr double h_m = 100.0;
  Mat3 G;
  for (int j = 0; j < 3; ++j) {
    Vec3 d = Vec3::Zero();
    d[j] = h_m;
    G.col(j) = (gravity_e(p_eb_e + d) - gravity_e(p_eb_e - d)) / (2.0 * h_m);
  }
  return G;
}

}  // namespace prenav::geo
