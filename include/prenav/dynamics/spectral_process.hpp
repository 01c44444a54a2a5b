#pragma once
// Smooth random processes for truth trajectories: x(t) = sum_i a_i cos(w_i (t - t0) + phi_i),
// the spectral representation of a stationary process (Shinozuka), with exact derivatives and
// integrals, so a trajectory built from them keeps the exact IMU truth (dynamics/truth.hpp).
//
// The frequencies w_i are drawn log-uniformly inside n bins spanning [w_min, w_max], the
// phases uniformly; a_i = sqrt(2 G(w_i) dw_i) for a one-sided spectral density G with
// int_0^inf G dw = the variance. Band-limited (w_max): the motion is as smooth as an
// aircraft's, where the filter's white-noise models are the idealisation.
#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <random>
#include <vector>

namespace prenav::dynamics {

class SpectralProcess {
 public:
  SpectralProcess() = default;  // x = 0
  /// A process of one-sided spectral density G on [w_min, w_max] rad/s, n components.
  SpectralProcess(const std::function<double(double)>& G, double w_min, double w_max, int n,
                  std::mt19937_64& rng, double t0_s = 0.0);

  /// First-order Gauss-Markov: G(w) = (2 sigma^2 tau / pi) / (1 + (w tau)^2), variance sigma^2
  /// (less the part outside the band).
  static SpectralProcess gauss_markov(double sigma, double tau_s, double w_max, int n,
                                      std::mt19937_64& rng, double t0_s = 0.0);
  /// A random walk of white-noise intensity q (E[x(t) - x(0)]^2 = q t): G(w) = q / (pi w^2),
  /// from w_min (below 1 / the span it is used over, so it wanders like one) to w_max.
  static SpectralProcess random_walk(double q, double w_min, double w_max, int n,
                                     std::mt19937_64& rng, double t0_s = 0.0);

  /// x and its first two derivatives at t.
  Eigen::Vector3d value(double t_s) const;
  /// [int_t0^t x, x, x', x''] (the integral from t0, so 0 at t0).
  Eigen::Vector4d with_integral(double t_s) const;
  /// [int int x, int x, x, x'] from t0 (both integrals 0 at t0).
  Eigen::Vector4d with_double_integral(double t_s) const;

  /// The process plus another of the same t0 (their components side by side).
  SpectralProcess& operator+=(const SpectralProcess& o);
  /// The process times k.
  SpectralProcess scaled(double k) const;
  bool empty() const { return a_.empty(); }
  /// Its variance, sum a_i^2 / 2.
  double variance() const;

 private:
  double t0_s_ = 0.0;
  std::vector<double> a_, w_, phi_;
};

}  // namespace prenav::dynamics
