#include <prenav/update/curve_fit.hpp>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

namespace prenav::update {

namespace {
int distinct(const std::vector<double>& a) {
  std::set<double> s(a.begin(), a.end());
  return static_cast<int>(s.size());
}
}  // namespace

NegatedGaussian fit_negated_gaussian(const std::vector<double>& a, const std::vector<double>& c,
                                     double centre, double s_min, double s_max) {
  NegatedGaussian best;
  best.centre = centre;
  if (a.size() != c.size() || distinct(a) < 3 || !(s_min > 0.0) || !(s_max > s_min)) return best;
  // For a fixed width the model is linear in (b, A): scan the width on a log grid and solve
  // each least-squares problem exactly; the best width wins. Robust for the handful of points
  // a search records, where a general nonlinear fit would wander.
  const int n = static_cast<int>(a.size());
  const int grid = 240;
  double best_sse = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd X(n, 2);
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) y(i) = c[i];
  for (int j = 0; j <= grid; ++j) {
    const double s = s_min * std::pow(s_max / s_min, static_cast<double>(j) / grid);
    for (int i = 0; i < n; ++i) {
      const double d = (a[i] - centre) / s;
      X(i, 0) = 1.0;
      X(i, 1) = -std::exp(-0.5 * d * d);
    }
    const Eigen::Vector2d beta = X.colPivHouseholderQr().solve(y);
    if (!(beta(1) > 0.0)) continue;
    const double sse = (X * beta - y).squaredNorm();
    if (sse < best_sse) {
      best_sse = sse;
      best.b = beta(0);
      best.A = beta(1);
      best.s = s;
      best.ok = true;
    }
  }
  if (best.ok) best.rms = std::sqrt(best_sse / n);
  return best;
}

Parabola fit_parabola(const std::vector<double>& a, const std::vector<double>& c, double centre) {
  Parabola p;
  if (a.size() != c.size() || distinct(a) < 3) return p;
  const int n = static_cast<int>(a.size());
  Eigen::MatrixXd X(n, 3);
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) {
    const double d = a[i] - centre;
    X(i, 0) = 1.0;
    X(i, 1) = d;
    X(i, 2) = 0.5 * d * d;
    y(i) = c[i];
  }
  const Eigen::Vector3d beta = X.colPivHouseholderQr().solve(y);
  p.c0 = beta(0);
  p.g = beta(1);
  p.k = beta(2);
  p.ok = std::isfinite(p.k);
  return p;
}

}  // namespace prenav::update
