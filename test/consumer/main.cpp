// A program outside the project that links the installed prenav::prenav.
#include <prenav/geo/earth.hpp>

#include <cmath>
#include <cstdio>

int main() {
  const prenav::geo::Lla lla{0.7, -1.4, 9000.0};
  const prenav::geo::Lla back = prenav::geo::ecef_to_lla(prenav::geo::lla_to_ecef(lla));
  const double err_m = std::abs(back.h_m - lla.h_m);
  std::printf("round trip height error %.3g m\n", err_m);
  return err_m < 1e-6 ? 0 : 1;
}
