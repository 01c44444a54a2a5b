#include <prenav/filter/consistency.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace prenav::filter {

double gamma_p(double a, double x) {
  // Series for x < a + 1, else Lentz's continued fraction for Q = 1 - P (Numerical Recipes
  // 6.2, written from the formulas).
  if (x <= 0.0) return 0.0;
  const double log_prefix = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1.0) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 1000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::abs(term) < std::abs(sum) * 1e-16) break;
    }
    return sum * std::exp(log_prefix);
  }
  constexpr double tiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 1000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1.0) < 1e-16) break;
  }
  return 1.0 - std::exp(log_prefix) * h;
}

double chi2_quantile(double q, double k) {
  if (!(q > 0.0 && q < 1.0) || !(k > 0.0)) throw std::invalid_argument("chi2_quantile: bad q or k");
  double lo = 0.0, hi = std::max(1.0, k);
  while (gamma_p(0.5 * k, 0.5 * hi) < q) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (gamma_p(0.5 * k, 0.5 * mid) < q ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace prenav::filter
