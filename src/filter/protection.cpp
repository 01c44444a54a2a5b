#include <prenav/filter/ekf.hpp>
#include <prenav/filter/protection.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace prenav::filter {

double two_sided_normal_k(double p) {
  if (!(p > 0.0 && p < 1.0)) throw std::invalid_argument("two_sided_normal_k: p outside (0, 1)");
  // P(|N| > K) = erfc(K / sqrt 2), decreasing in K: bisection to 1e-12 relative.
  double lo = 0.0, hi = 1.0;
  while (std::erfc(hi / std::sqrt(2.0)) > p) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (std::erfc(mid / std::sqrt(2.0)) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double noncentral_chi2_cdf(double x, int k_even, double lambda) {
  if (k_even <= 0 || k_even % 2 != 0 || !(lambda >= 0.0)) {
    throw std::invalid_argument("noncentral_chi2_cdf: k must be even and positive, lambda >= 0");
  }
  if (!(x > 0.0)) return 0.0;
  // chi2_k(lambda) = chi2_{k + 2J}, J ~ Poisson(lambda / 2); for even m = k + 2j,
  // P(chi2_m <= x) = 1 - e^{-x/2} sum_{i < m/2} (x/2)^i / i!.
  const double h = 0.5 * x, mu = 0.5 * lambda;
  // Terms of the Poisson weights around their mode first would be exact; the plain sum is
  // enough here (lambda below a few hundred): stop when the weights left are below 1e-17.
  double tail_sum = 0.0;  // sum_{i < m/2} (x/2)^i / i! for the current m, built incrementally
  double term = 1.0;      // (x/2)^i / i!
  int i = 0;
  const auto central_cdf = [&](int half_m) {
    while (i < half_m) {
      tail_sum += term;
      ++i;
      term *= h / i;
    }
    return std::max(0.0, 1.0 - std::exp(-h) * tail_sum);
  };
  double cdf = 0.0, weight = std::exp(-mu), weights = 0.0;
  for (int j = 0; j < 100000; ++j) {
    cdf += weight * central_cdf(k_even / 2 + j);
    weights += weight;
    if (1.0 - weights < 1e-17 && j > mu) break;
    weight *= mu / (j + 1);
  }
  return std::min(1.0, cdf);
}

double noncentrality_for_missed_detection(double threshold, int k_even, double p_md) {
  if (!(p_md > 0.0)) throw std::invalid_argument("missed detection probability must be > 0");
  if (p_md >= noncentral_chi2_cdf(threshold, k_even, 0.0)) return 0.0;
  double lo = 0.0, hi = std::max(1.0, threshold);
  while (noncentral_chi2_cdf(threshold, k_even, hi) > p_md) hi *= 2.0;
  for (int it = 0; it < 200 && hi - lo > 1e-10 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (noncentral_chi2_cdf(threshold, k_even, mid) > p_md ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

ProtectionModel::ProtectionModel(const ProtectionConfig& config, double gate_nis)
    : config_(config) {
  if (!(config.integrity_risk > 0.0 && config.integrity_risk < 1.0) ||
      !(config.fault_probability > 0.0 && config.fault_probability <= 1.0) ||
      config.fault_hypotheses < 0 ||
      config.fault_hypotheses > RelativeNavFilter::kMaxFaultHypotheses) {
    throw std::invalid_argument(
        "protection: integrity_risk in (0, 1), fault_probability in (0, 1], fault_hypotheses "
        "in [0, 4]");
  }
  constexpr int kAxes = 6;
  const int n = std::max(1, config.fault_hypotheses);
  const double p0 = 0.5 * config.integrity_risk / kAxes;
  const double pk = p0 / n;
  k0_ = two_sided_normal_k(config.fault_hypotheses > 0 ? p0 : 2.0 * p0);
  kf_ = two_sided_normal_k(pk);
  lambda_md_ =
      noncentrality_for_missed_detection(gate_nis, 6, std::min(1.0, pk / config.fault_probability));
}

ProtectionLevels ProtectionModel::levels(const Mat6& cov_W, const Mat6* sep_W, int n) const {
  ProtectionLevels pl;
  n = std::min(n, config_.fault_hypotheses);
  Vec6 bound;
  for (int a = 0; a < 6; ++a) {
    const double var = cov_W(a, a);
    bound(a) = k0_ * std::sqrt(std::max(0.0, var));
    for (int k = 0; k < n; ++k) {
      const double sep = std::max(0.0, sep_W[k](a, a));
      bound(a) = std::max(bound(a), std::sqrt(lambda_md_ * sep) + kf_ * std::sqrt(var + sep));
    }
    if (!std::isfinite(var)) bound(a) = std::numeric_limits<double>::infinity();
  }
  pl.position_W_m = bound.head<3>();
  pl.radial_m = bound.head<3>().norm();
  pl.attitude_W_deg = bound.tail<3>() * (180.0 / M_PI);
  pl.hypotheses = n;
  return pl;
}

}  // namespace prenav::filter
