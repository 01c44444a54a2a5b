#pragma once
// WGS-84 Earth model: geodetic <-> ECEF, the local NED frame, radii of curvature, gravity.
#include <prenav/geo/rotation.hpp>

namespace prenav::geo {

/// Geodetic position: latitude and longitude in rad, height above the ellipsoid in m.
struct Lla {
  double lat_rad = 0.0;
  double lon_rad = 0.0;
  double h_m = 0.0;
};

/// Geodetic -> ECEF position p_eb_e (m).
Vec3 lla_to_ecef(const Lla& lla);

/// ECEF -> geodetic, exact to well below a micrometre anywhere outside the Earth's core
/// (Bowring's iteration started from his closed-form guess, iterated to convergence).
Lla ecef_to_lla(const Vec3& p_e);

/// DCM from the local NED frame at (lat, lon) to ECEF, C_n_e; its transpose is C_e_n.
Mat3 C_n_e(double lat_rad, double lon_rad);
inline Mat3 C_e_n(double lat_rad, double lon_rad) { return C_n_e(lat_rad, lon_rad).transpose(); }

/// Meridian (north-south) radius of curvature R_N (m).
double meridian_radius_m(double lat_rad);
/// Transverse (prime vertical, east-west) radius of curvature R_E (m).
double transverse_radius_m(double lat_rad);

/// Earth rotation vector omega_ie_e (rad/s), along the ECEF z axis.
Vec3 omega_ie_e();

/// Normal (Somigliana) gravity magnitude on the ellipsoid surface at geodetic latitude (m/s^2).
double normal_gravity_m_per_s2(double lat_rad);

/// Gravitational acceleration gamma_ib_e (m/s^2) at p_eb_e: the WGS-84 normal field's.
Vec3 gravitation_e(const Vec3& p_eb_e);

/// Gravity g_b_e = gamma_ib_e - Omega_ie_e Omega_ie_e p_eb_e (2.34): gravitation plus the
/// centrifugal term, i.e. what a plumb bob fixed to the Earth feels. Exact normal gravity of
/// the WGS-84 ellipsoid at any point outside it (no series truncation).
Vec3 gravity_e(const Vec3& p_eb_e);

/// Gravity gradient d g_b_e / d p_eb_e (3x3), used by the INS error model (3.7).
Mat3 gravity_gradient_e(const Vec3& p_eb_e);

}  // namespace prenav::geo
