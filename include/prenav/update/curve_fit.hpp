#pragma once
// Small fits the searches use to turn recorded scores into a step and a covariance R.
#include <vector>

namespace prenav::update {

/// A negated Gaussian c(a) = b - A exp(-(a - m)^2 / (2 s^2)) fitted to an error curve
/// (thesis figure 3.1); its variance s^2 is the thesis's measurement variance for that degree
/// of freedom. The centre m is held at `centre` (the search's best match).
struct NegatedGaussian {
  double b = 0.0, A = 0.0, s = 0.0, centre = 0.0;
  double rms = 0.0;  // residual of the fit
  bool ok = false;   // false: fewer than 3 distinct abscissae, or no A > 0 fits
};
NegatedGaussian fit_negated_gaussian(const std::vector<double>& a, const std::vector<double>& c,
                                     double centre, double s_min, double s_max);

/// A parabola c(a) = c0 + g (a - centre) + k/2 (a - centre)^2 by least squares; ok = false for
/// fewer than 3 distinct abscissae.
struct Parabola {
  double c0 = 0.0, g = 0.0, k = 0.0;
  bool ok = false;
  /// The abscissa of the extremum (centre when k == 0).
  double vertex(double centre) const { return k != 0.0 ? centre - g / k : centre; }
};
Parabola fit_parabola(const std::vector<double>& a, const std::vector<double>& c, double centre);

}  // namespace prenav::update
