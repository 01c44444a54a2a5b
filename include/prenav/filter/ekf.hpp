#pragma once
// The relative-navigation extended Kalman filter (section 3.2): the wing's nominal mechanized
// at the IMU rate, the lead's nominal by its model, the 24-state error covariance propagated
// by Van Loan at the filter rate, and relative-pose updates (from the image update, or any
// relative pose sensor) in Joseph form with error-state feedback and reset.
//
// Flight-software properties: fixed-size Eigen types throughout, and propagate(), update(),
// predicted_measurement(), measurement_covariance_prior(), H() and state() do no heap
// allocation (test/filter/allocation_test.cpp counts them).
//
// Time: propagate() takes the IMU samples in order; update() takes a measurement of the
// current time (the caller propagates to the measurement's time first; the pose is applied
// at the nominal's time, whose distance from z.t_s is at most one IMU interval when the
// caller does so).
#include <prenav/filter/config.hpp>
#include <prenav/filter/state.hpp>
#include <prenav/geo/relative_pose.hpp>
#include <prenav/ins/imu_sample.hpp>
#include <prenav/ins/strapdown.hpp>

#include <array>

namespace prenav::filter {

/// What one update did.
struct UpdateResult {
  bool applied = false;            // false if S was not positive definite (nothing changed)
  Vec6 innovation = Vec6::Zero();  // z [-] h(x_prior), in the RelativePose perturbation coords
  Mat6 S = Mat6::Zero();           // H P H^T + R
  double nis = 0.0;                // innovation^T S^-1 innovation, ~ chi2(6) if consistent
};

class RelativeNavFilter {
 public:
  /// Start from a nominal state and covariance P0 (24x24, symmetric positive definite).
  RelativeNavFilter(const FilterConfig& config, const NominalState& initial, const Mat24& P0);
  /// Start with P0 = config.initial_covariance() (Table 4.2 and the IMU bias sigmas).
  RelativeNavFilter(const FilterConfig& config, const NominalState& initial);

  /// One IMU sample: bias-compensate and mechanize the wing, advance the lead's model, and
  /// propagate the covariance whenever a filter period (1 / filter_rate_hz) has accumulated.
  void propagate(const ins::ImuSample& imu);

  /// Propagate the covariance over the interval accumulated since the last covariance step
  /// (update() does this first); afterwards covariance_time_s() equals the nominal's time.
  void propagate_covariance();

  /// A relative-pose update with the measurement's R (Joseph form, feedback, reset).
  UpdateResult update(const geo::RelativePoseMeasurement& z);

  /// What update(z) would see - innovation, S and NIS - without changing the estimate (it
  /// propagates the covariance to the current time first, like update()). applied is false.
  /// The NIS gate of filter/health.hpp decides on it before calling update().
  UpdateResult evaluate(const geo::RelativePoseMeasurement& z);

  /// P <- factor P (factor >= 1): the filter declares itself less certain, e.g. when it
  /// re-acquires after consecutive rejected measurements (filter/health.hpp).
  void inflate_covariance(double factor);

  /// P <- P + dP (dP symmetric positive semi-definite): an error independent of the estimate's
  /// is added, e.g. the initial covariance when a run of gated frames re-initialises the
  /// filter (filter/health.hpp). The consider cross-covariance and the fault separations are
  /// unchanged (an independent error correlates with neither). A dP with a negative or
  /// non-finite diagonal is ignored: it would make the filter more certain by fiat.
  void widen_covariance(const Mat24& dP);

  /// How often P had to be repaired to stay symmetric positive definite (it was not after a
  /// propagation or update step; see enforce_symmetric_pd in filter/health.hpp), and whether
  /// it is finite (a NaN or an infinity cannot be repaired: the filter has diverged).
  int covariance_repairs() const { return covariance_repairs_; }
  bool covariance_finite() const { return covariance_finite_; }

  /// Relative position and attitude of the tanker w.r.t. the wing body, in W and in n, with
  /// covariances from P as of covariance_time_s().
  RelativeNavSolution state() const;

  /// h(x_hat): the predicted pose of the lead in the camera frame, (2.42)-(2.43).
  geo::RelativePose predicted_measurement() const;
  /// H P H^T (6x6), the prior covariance of the predicted pose; propagates the covariance to
  /// the current time first, like update(). The image update sizes its perturbations with it
  /// (3.22)-(3.23).
  Mat6 measurement_covariance_prior();
  /// The analytical measurement Jacobian at the current nominal.
  Mat6x24 H() const;

  /// Fault hypotheses for the protection levels (filter/protection.hpp): for each of the
  /// last kMaxFaultHypotheses applied measurements (newest first), the map L from a fault of
  /// that measurement, in the metric its NIS gate saw (f = S^(1/2) u), to the state now: the
  /// worst fault with non-centrality lambda moves an axis a by sqrt(lambda) |(J L)_a|. At the
  /// update L = K S^(1/2) (so L L^T = K S K^T = P- - P+ for the plain update); it then follows
  /// the fault's own dynamics: L <- Phi L at each covariance step and L <- (I - K H) L at each
  /// later update (a fault enters the estimate once and is then filtered like any error) -
  /// Joerger & Pervan's fault-mode slope for a Kalman filter.
  static constexpr int kMaxFaultHypotheses = 4;
  int fault_hypotheses() const { return n_separations_; }
  const Mat24x6& separation_factor(int k) const { return L_sep_[static_cast<std::size_t>(k)]; }

  /// Everything propagate(), propagate_covariance(), update() and inflate_covariance() change,
  /// in fixed-size members: the filter at one instant. The navigator (nav/navigator.hpp) keeps
  /// a ring of them to apply a delayed measurement at its capture time; restoring one and
  /// repeating the same calls repeats the same arithmetic, bit for bit. No heap allocation.
  struct Snapshot {
    NominalState x;
    ins::StrapdownHistory ins_history;
    Mat24 P = Mat24::Zero();
    Mat24xC P_xc = Mat24xC::Zero();
    MatC P_cc = MatC::Zero();
    double pending_dt_s = 0.0;
    double unaided_s = 0.0;
    Vec3 dv_n_sum = Vec3::Zero();
    Mat3 C_e_n = Mat3::Identity();
    int covariance_repairs = 0;
    bool covariance_finite = true;
    std::array<Mat24x6, kMaxFaultHypotheses> L_sep{};
    int n_separations = 0;
  };
  void snapshot(Snapshot& out) const;
  void restore(const Snapshot& s);

  const NominalState& nominal() const { return x_; }
  const Mat24& covariance() const { return P_; }
  /// The consider parameters' cross-covariance with the state and their own covariance
  /// (ConsiderConfig; zero when it is inactive).
  const Mat24xC& consider_cross_covariance() const { return P_xc_; }
  const MatC& consider_covariance() const { return P_cc_; }
  double covariance_time_s() const { return x_.wing.t_s - pending_dt_s_; }
  const FilterConfig& config() const { return config_; }
  /// The reference speed the lead's v_x deviation decays toward (LeadModelConfig).
  double lead_vx_ref_m_per_s() const { return vx_ref_m_per_s_; }

 private:
  FilterConfig config_;
  Vec18 q_psd_;
  double period_s_;
  double vx_ref_m_per_s_;
  NominalState x_;
  ins::Strapdown ins_;
  Mat24 P_;
  // Schmidt-Kalman consider parameters (ConsiderConfig): propagated and updated in P's cross
  // terms, never estimated. Only when the configuration carries them.
  bool consider_ = false;
  Mat24xC P_xc_ = Mat24xC::Zero();
  MatC P_cc_ = MatC::Zero();
  VecC consider_decay_per_s_ = VecC::Zero();  // 1 / tau of the Gauss-Markov ones, else 0
  double pending_dt_s_ = 0.0;
  // Time since the last applied update: the lead's second-order velocity error drifts the
  // position linearly over it (propagate_covariance).
  double unaided_s_ = 0.0;
  Vec3 dv_n_sum_ = Vec3::Zero();   // integral of the specific force in n over the pending time
  Mat3 C_e_n_ = Mat3::Identity();  // NED at the wing, refreshed at each covariance step
  int covariance_repairs_ = 0;
  bool covariance_finite_ = true;
  std::array<Mat24x6, kMaxFaultHypotheses> L_sep_{};
  int n_separations_ = 0;
  void enforce_covariance();
  void update_separations(const Mat24& IKH, const Mat24x6& L_new);
};

}  // namespace prenav::filter
