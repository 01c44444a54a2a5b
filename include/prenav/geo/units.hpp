#pragma once
// The one home of unit constants. Everything inside the library is SI (metres, seconds,
// radians); these convert at the edges only: configuration files, printed figures, tests that
// state a tolerance in degrees.
namespace prenav::geo {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegToRad = kPi / 180.0;
inline constexpr double kRadToDeg = 180.0 / kPi;

constexpr double deg_to_rad(double deg) { return deg * kDegToRad; }
constexpr double rad_to_deg(double rad) { return rad * kRadToDeg; }

}  // namespace prenav::geo
