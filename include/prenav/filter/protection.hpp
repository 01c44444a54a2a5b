#pragma once
// Protection levels: bounds on the relative-pose error that hold with probability 1 - P_HMI
// per epoch, as precision-approach navigation states them (RTCA DO-229 and ARAIM's
// multiple-hypothesis solution separation, Blanch et al. 2015), for a Kalman filter whose
// measurements may each be faulted (Joerger & Pervan 2013, "Kalman filter-based integrity
// monitoring against sensor faults").
//
// Hypotheses: H0, every measurement fault-free (the error is N(0, P), P with the consider
// terms); Hk, the k-th most recent applied image measurement carried a fault f of any size
// and direction that its NIS gate let through. Under Hk the error is the fault's effect on
// the solution (cov(x_hat - x_hat_without_k) = L_k L_k^T, RelativeNavFilter's separation
// factors) plus the noise of the solution without k (P + L_k L_k^T). A fault f with
// non-centrality lambda = f^T S^-1 f moves an axis by at most sqrt(lambda) sigma_sep (Cauchy-
// Schwarz in S's metric); the gate misses it with probability P(chi2_6(lambda) <= T), so the
// fault that must be bounded is the one whose missed-detection probability is the risk left
// to that hypothesis: lambda_md with P(chi2_6(lambda_md) <= T) = P_md.
//
// Allocation of P_HMI (per epoch): half to H0, half to the faults; each split evenly over the
// six axes (three positions, three attitudes) and, for the faults, over the hypotheses with
// prior probability p_fault each. Per axis a:
//   PL0_a = K(P_HMI / 2 / 6) sigma_a                        (K two-sided normal quantile)
//   PLk_a = sqrt(lambda_md) sigma_sep_k,a + K(P_HMI / 2 / 6 / n) sqrt(sigma_a^2 + sigma_sep_k,a^2)
//           with P_md = min(1, P_HMI / 2 / 6 / n / p_fault)
//   PL_a = max(PL0_a, max_k PLk_a).
// Radial: sqrt(PL_x^2 + PL_y^2 + PL_z^2) (every axis inside its PL puts the vector inside it).
// A fault that persists over many measurements (an airframe unlike the model, a bent wing)
// is not one of these hypotheses: the consider terms carry it in P (H0).
#include <prenav/filter/state.hpp>

#include <cmath>
#include <limits>

namespace prenav::filter {

struct ProtectionConfig {
  double integrity_risk = 1e-7;     // P_HMI per epoch (precision approach)
  double fault_probability = 1e-3;  // prior probability that one image measurement is faulted
  int fault_hypotheses = 3;         // the last n applied measurements (<= kMaxFaultHypotheses)
};

struct ProtectionLevels {
  Vec3 position_W_m = Vec3::Constant(std::numeric_limits<double>::infinity());  // x, y, z of W
  double radial_m = std::numeric_limits<double>::infinity();
  Vec3 attitude_W_deg = Vec3::Constant(std::numeric_limits<double>::infinity());
  int hypotheses = 0;  // fault hypotheses that were bounded (besides H0)
  bool finite() const { return std::isfinite(radial_m) && attitude_W_deg.allFinite(); }
};

/// K with P(|N(0,1)| > K) = p (0 < p < 1): the two-sided normal quantile.
double two_sided_normal_k(double p);
/// P(chi2_k(lambda) <= x), the non-central chi-square CDF for even k (a Poisson mixture of
/// central chi-square CDFs of even degrees, each in closed form).
double noncentral_chi2_cdf(double x, int k_even, double lambda);
/// The non-centrality lambda with P(chi2_k(lambda) <= threshold) = p_md (0 when p_md is at or
/// above the central CDF, i.e. no fault is needed to be missed that often).
double noncentrality_for_missed_detection(double threshold, int k_even, double p_md);

/// The allocation's constants, computed once for a configuration and a NIS gate `gate_nis`
/// on 6-dof measurements; levels() does no allocation and no search.
class ProtectionModel {
 public:
  ProtectionModel(const ProtectionConfig& config, double gate_nis);
  /// The protection levels of a relative pose with covariance cov_W (6x6, [dp; dphi] in W)
  /// and the separation covariances sep_W[0..n) of its fault hypotheses (n is capped at the
  /// configured number).
  ProtectionLevels levels(const Mat6& cov_W, const Mat6* sep_W, int n) const;

  const ProtectionConfig& config() const { return config_; }
  double k_fault_free() const { return k0_; }      // K(P_HMI / 2 / 6)
  double k_fault() const { return kf_; }           // K(P_HMI / 2 / 6 / n)
  double lambda_md() const { return lambda_md_; }  // the fault bounded under each Hk

 private:
  ProtectionConfig config_;
  double k0_ = 0.0, kf_ = 0.0, lambda_md_ = 0.0;
};

}  // namespace prenav::filter
