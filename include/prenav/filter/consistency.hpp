#pragma once
// Filter consistency statistics: NEES/NIS and chi-square quantiles for their bounds.
#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <cmath>

namespace prenav::filter {

/// Standard normal quantile, Acklam's rational approximation with one Halley refinement
/// step (absolute error < 1e-12 on (1e-12, 1 - 1e-12)).
double normal_quantile(double p);

/// Chi-square quantile with `dof` degrees of freedom by the Wilson-Hilferty approximation
/// dof (1 - 2/(9 dof) + z_p sqrt(2/(9 dof)))^3; relative error < 1e-3 for dof >= 6 at the
/// 2.5 % and 97.5 % points, < 1e-5 for dof >= 100 (the sizes the NEES/NIS tests use).
double chi2_quantile(double p, double dof);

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
