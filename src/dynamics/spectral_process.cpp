#include <prenav/dynamics/spectral_process.hpp>
#include <prenav/geo/units.hpp>

#include <cmath>
#include <stdexcept>

namespace prenav::dynamics {

SpectralProcess::SpectralProcess(const std::function<double(double)>& G, double w_min, double w_max,
                                 int n, std::mt19937_64& rng, double t0_s)
    : t0_s_(t0_s) {
  if (!(w_min > 0.0 && w_max > w_min && n >= 1)) {
    throw std::invalid_argument("SpectralProcess: need 0 < w_min < w_max and n >= 1");
  }
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double lr = std::log(w_max / w_min) / n;
  for (int i = 0; i < n; ++i) {
    const double lo = w_min * std::exp(lr * i), hi = w_min * std::exp(lr * (i + 1));
    const double w = lo * std::exp(lr * u(rng));  // log-uniform inside the bin
    const double phi = 2.0 * geo::kPi * u(rng);
    a_.push_back(std::sqrt(2.0 * G(w) * (hi - lo)));
    w_.push_back(w);
    phi_.push_back(phi);
  }
}

SpectralProcess SpectralProcess::gauss_markov(double sigma, double tau_s, double w_max, int n,
                                              std::mt19937_64& rng, double t0_s) {
  if (!(sigma > 0.0)) return SpectralProcess{};
  const auto G = [=](double w) {
    return 2.0 * sigma * sigma * tau_s / geo::kPi / (1.0 + w * w * tau_s * tau_s);
  };
  // Below 1 / (20 tau) the spectrum is flat and holds under 3% of the variance.
  return {G, 0.05 / tau_s, w_max, n, rng, t0_s};
}

SpectralProcess SpectralProcess::random_walk(double q, double w_min, double w_max, int n,
                                             std::mt19937_64& rng, double t0_s) {
  if (!(q > 0.0)) return SpectralProcess{};
  return {[=](double w) { return q / (geo::kPi * w * w); }, w_min, w_max, n, rng, t0_s};
}

Eigen::Vector3d SpectralProcess::value(double t_s) const {
  const double tau = t_s - t0_s_;
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < a_.size(); ++i) {
    const double c = std::cos(w_[i] * tau + phi_[i]), s = std::sin(w_[i] * tau + phi_[i]);
    x(0) += a_[i] * c;
    x(1) -= a_[i] * w_[i] * s;
    x(2) -= a_[i] * w_[i] * w_[i] * c;
  }
  return x;
}

Eigen::Vector4d SpectralProcess::with_integral(double t_s) const {
  const double tau = t_s - t0_s_;
  Eigen::Vector4d x = Eigen::Vector4d::Zero();
  for (std::size_t i = 0; i < a_.size(); ++i) {
    const double c = std::cos(w_[i] * tau + phi_[i]), s = std::sin(w_[i] * tau + phi_[i]);
    x(0) += a_[i] / w_[i] * (s - std::sin(phi_[i]));
    x(1) += a_[i] * c;
    x(2) -= a_[i] * w_[i] * s;
    x(3) -= a_[i] * w_[i] * w_[i] * c;
  }
  return x;
}

Eigen::Vector4d SpectralProcess::with_double_integral(double t_s) const {
  const double tau = t_s - t0_s_;
  Eigen::Vector4d x = Eigen::Vector4d::Zero();
  for (std::size_t i = 0; i < a_.size(); ++i) {
    const double w = w_[i], p = phi_[i];
    const double c = std::cos(w * tau + p), s = std::sin(w * tau + p);
    // int_0^tau (a / w)(sin(w u + p) - sin p) du
    x(0) += a_[i] / w * ((std::cos(p) - c) / w - tau * std::sin(p));
    x(1) += a_[i] / w * (s - std::sin(p));
    x(2) += a_[i] * c;
    x(3) -= a_[i] * w * s;
  }
  return x;
}

SpectralProcess& SpectralProcess::operator+=(const SpectralProcess& o) {
  if (empty()) t0_s_ = o.t0_s_;
  if (!o.empty() && o.t0_s_ != t0_s_) {
    throw std::invalid_argument("SpectralProcess: sums need the same t0");
  }
  a_.insert(a_.end(), o.a_.begin(), o.a_.end());
  w_.insert(w_.end(), o.w_.begin(), o.w_.end());
  phi_.insert(phi_.end(), o.phi_.begin(), o.phi_.end());
  return *this;
}

SpectralProcess SpectralProcess::scaled(double k) const {
  SpectralProcess s = *this;
  for (double& a : s.a_) a *= k;
  return s;
}

double SpectralProcess::variance() const {
  double v = 0.0;
  for (double a : a_) v += 0.5 * a * a;
  return v;
}

}  // namespace prenav::dynamics
