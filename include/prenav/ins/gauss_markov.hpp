#pragma once
// First-order Gauss-Markov process x' = -x/tau + w, the bias model (3.3)-(3.4), discretised
// exactly: over any dt
//   x(k+1) = exp(-dt/tau) x(k) + w_k,   var(w_k) = sigma^2 (1 - exp(-2 dt/tau)),
// which keeps the stationary variance at sigma^2 for every dt (the Euler form
// x + (-x/tau) dt + sqrt(2 sigma^2 dt / tau) n drifts in variance by O(dt/tau)).
#include <Eigen/Core>

#include <cmath>
#include <random>

namespace prenav::ins {

/// Transition factor and driving-noise std of one exact step.
struct GaussMarkovStep {
  double phi = 1.0;          // exp(-dt/tau)
  double drive_sigma = 0.0;  // sigma sqrt(1 - exp(-2 dt/tau))
};

inline GaussMarkovStep gauss_markov_step(double sigma, double tau_s, double dt_s) {
  // expm1 keeps 1 - exp(-2 dt/tau) accurate when dt/tau ~ 1e-6 (IMU rate against an hour).
  return GaussMarkovStep{std::exp(-dt_s / tau_s),
                         sigma * std::sqrt(-std::expm1(-2.0 * dt_s / tau_s))};
}

/// Three independent axes of one Gauss-Markov process, started stationary.
class GaussMarkov3 {
 public:
  GaussMarkov3(double sigma, double tau_s) : sigma_(sigma), tau_s_(tau_s) {}

  /// Draw the state from the stationary distribution N(0, sigma^2).
  void draw_stationary(std::mt19937_64& rng, std::normal_distribution<double>& normal) {
    for (int i = 0; i < 3; ++i) x_[i] = sigma_ * normal(rng);
  }
  /// Advance by dt (the transition is cached for a repeated dt).
  const Eigen::Vector3d& step(double dt_s, std::mt19937_64& rng,
                              std::normal_distribution<double>& normal) {
    if (dt_s != cached_dt_s_) {
      step_ = gauss_markov_step(sigma_, tau_s_, dt_s);
      cached_dt_s_ = dt_s;
    }
    for (int i = 0; i < 3; ++i) x_[i] = step_.phi * x_[i] + step_.drive_sigma * normal(rng);
    return x_;
  }
  const Eigen::Vector3d& value() const { return x_; }
  double sigma() const { return sigma_; }
  double tau_s() const { return tau_s_; }

 private:
  double sigma_;
  double tau_s_;
  double cached_dt_s_ = -1.0;
  GaussMarkovStep step_;
  Eigen::Vector3d x_ = Eigen::Vector3d::Zero();
};

}  // namespace prenav::ins
