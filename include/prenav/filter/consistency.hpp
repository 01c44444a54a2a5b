#pragma once
// Filter consistency statistics: NEES/NIS and chi-square quantiles for their bounds.
#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <cmath>

namespace prenav::filter {

/// The regularised lower incomplete gamma function P(a, x) (the chi-square CDF is
/// P(k / 2, x / 2)).
double gamma_p(double a, double x);

/// The quantile q of chi-square with k degrees of freedom: P(k / 2, x / 2) = q inverted by
/// bisection to 1e-12 relative. The one chi-square quantile of the project: NEES and NIS
/// bounds in the summaries and the tests.
double chi2_quantile(double q, double k);

/// e^T P^-1 e, computed on the correlation matrix (P scaled by its diagonal) so that states
/// of very different units (metres and 1e-8 rad/s gyro biases) do not ruin the conditioning.
template <int N>
double normalized_error_squared(const Eigen::Matrix<double, N, 1>& e,
                                const Eigen::Matrix<double, N, N>& P) {
  const Eigen::Matrix<double, N, 1> d = P.diagonal().cwiseSqrt();
  const Eigen::Matrix<double, N, 1> es = e.cwiseQuotient(d);
  const Eigen::Matrix<double, N, N> Ps =
      d.cwiseInverse().asDiagonal() * P * d.cwiseInverse().asDiagonal();
  return es.dot(Ps.ldlt().solve(es));
}

}  // namespace prenav::filter
