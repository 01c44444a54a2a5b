#pragma once
// WGS-84 defining and derived constants (NIMA TR8350.2, 3rd ed.). SI units throughout.

namespace prenav::geo::wgs84 {

inline constexpr double a_m = 6378137.0;                   // semi-major axis
inline constexpr double f = 1.0 / 298.257223563;           // flattening
inline constexpr double b_m = a_m * (1.0 - f);             // semi-minor axis
inline constexpr double e2 = f * (2.0 - f);                // first eccentricity squared
inline constexpr double ep2 = e2 / (1.0 - e2);             // second eccentricity squared
inline constexpr double omega_ie_rad_per_s = 7.292115e-5;  // Earth rotation rate
inline constexpr double GM_m3_per_s2 = 3.986004418e14;  // gravitational constant incl. atmosphere
inline constexpr double gamma_equator_m_per_s2 = 9.7803253359;  // normal gravity at the equator
inline constexpr double gamma_pole_m_per_s2 = 9.8321849378;     // normal gravity at the poles

}  // namespace prenav::geo::wgs84
