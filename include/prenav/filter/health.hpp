#pragma once
// Estimator integrity: the health status of each relative-pose update, a NIS gate on the
// measurements, the re-acquisition policy after K consecutive rejections, and the repair that
// keeps the error covariance symmetric positive definite.
//
// The policy (IntegrityMonitor) is independent of where the measurement comes from; the
// simulator and the replay tools call it for every image frame:
//   1. prior = filter.measurement_covariance_prior() * monitor.prior_inflation(): the image
//      update's search sizes its perturbations with it (3.22)-(3.23), wider while
//      re-acquiring;
//   2. the image update either fails - monitor.record(kNoTarget) for a featureless frame or a
//      tanker outside the view, monitor.record(kSearchFailed) for a search that did not
//      converge - or yields z, and monitor.update(filter, z) gates and applies it.
#include <prenav/filter/config.hpp>
#include <prenav/filter/ekf.hpp>
#include <prenav/io/enum_names.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include <cmath>

namespace prenav::filter {

/// The outcome of one update opportunity (one camera frame).
enum class UpdateHealth {
  kAccepted,      // the measurement passed the gate and was applied
  kGated,         // the measurement's NIS exceeded the gate (or S was not positive definite)
  kNoTarget,      // no measurement: the frame shows no tanker (blank, featureless, outside)
  kSearchFailed,  // no measurement: the image update's search did not converge
};
inline constexpr io::EnumName<UpdateHealth> kUpdateHealthNames[] = {
    {UpdateHealth::kAccepted, "accepted"},
    {UpdateHealth::kGated, "gated"},
    {UpdateHealth::kNoTarget, "no_target"},
    {UpdateHealth::kSearchFailed, "search_failed"}};
const char* health_name(UpdateHealth h);

struct HealthCounts {
  int accepted = 0;
  int gated = 0;
  int no_target = 0;
  int search_failed = 0;
  int reacquisitions = 0;  // times K consecutive rejections started a re-acquisition
  int reacquired = 0;      // measurements accepted through the widened (re-acquisition) gate
  int reinitialised = 0;   // runs of gated frames that agreed (IntegrityConfig::agree_frames)
  int total() const { return accepted + gated + no_target + search_failed; }
  int rejected() const { return gated + no_target + search_failed; }
  HealthCounts& operator+=(const HealthCounts& o);
};

class IntegrityMonitor {
 public:
  explicit IntegrityMonitor(const IntegrityConfig& config = IntegrityConfig{});

  /// Gate z on the filter's NIS and apply it if it passes. While re-acquiring, a z that fails
  /// the gate against S = H P H^T + R is tried against lambda H P H^T + R (lambda =
  /// prior_inflation()); if it passes that, P is inflated by lambda first and z applied.
  /// `result` (optional) receives the filter's UpdateResult (applied tells whether it was).
  UpdateHealth update(RelativeNavFilter& filter, const geo::RelativePoseMeasurement& z,
                      UpdateResult* result = nullptr);

  /// The first frame of a run of gated frames that agree (IntegrityConfig::agree_frames): P
  /// widened by dP (the initial covariance), then z gated against the widened prior and
  /// applied if it passes (counted in reinitialised). The later frames of the run go through
  /// update(). The navigator calls this on the copy it tries the hypothesis on, and on the
  /// live filter only once the whole run has passed.
  UpdateHealth reinitialise(RelativeNavFilter& filter, const geo::RelativePoseMeasurement& z,
                            const Mat24& dP, UpdateResult* result = nullptr);

  /// The gate alone: does a measurement with this NIS pass?
  bool passes(double nis) const { return std::isfinite(nis) && nis <= config_.gate_nis; }

  /// Record an outcome decided elsewhere (kNoTarget, kSearchFailed; update() records its own).
  void record(UpdateHealth h);

  /// The factor for the image update's prior covariance: 1 while tracking; after K
  /// consecutive rejections reacquire_inflation, multiplied again after each further K, up to
  /// max_inflation; back to 1 at the next accepted update.
  double prior_inflation() const;
  bool reacquiring() const { return consecutive_rejections_ >= config_.reacquire_after; }
  int consecutive_rejections() const { return consecutive_rejections_; }
  const HealthCounts& counts() const { return counts_; }
  const IntegrityConfig& config() const { return config_; }

 private:
  IntegrityConfig config_;
  HealthCounts counts_;
  int consecutive_rejections_ = 0;
};

/// What enforce_symmetric_pd found.
enum class CovarianceCheck {
  kOk,         // symmetric positive definite (after symmetrisation)
  kRepaired,   // it was not; eigenvalues were raised to the floor
  kNonFinite,  // a NaN or an infinity: nothing to repair, the estimate is lost
};

/// Make P symmetric, and positive definite if it is not. The test and the repair work on the
/// correlation matrix D^-1/2 P D^-1/2 (D = |diag P|), because P's states differ by 16 orders
/// of magnitude in variance (metres^2 against gyro-bias (rad/s)^2): a Cholesky factor of P
/// itself fails on round-off, and a floor on its eigenvalues would swamp the small states.
/// Eigenvalues of the correlation matrix below `min_eig` are raised to it, which changes P
/// by at most about min_eig relative to each state's variance. Fixed-size matrices: no heap
/// allocation.
template <int N>
CovarianceCheck enforce_symmetric_pd(Eigen::Matrix<double, N, N>& P, double min_eig = 1e-12) {
  using Mat = Eigen::Matrix<double, N, N>;
  using Vec = Eigen::Matrix<double, N, 1>;
  if (!P.allFinite()) return CovarianceCheck::kNonFinite;
  P = (0.5 * (P + P.transpose())).eval();
  // A state with zero variance and no correlation is exactly known (PSD, not PD); it keeps
  // its zero row. Any other non-positive variance needs the repair.
  Eigen::Matrix<bool, N, 1> known;
  Vec s = P.diagonal().cwiseAbs().cwiseSqrt();
  bool diagonal_ok = true;
  for (int i = 0; i < N; ++i) {
    known[i] = P(i, i) == 0.0 && P.row(i).cwiseAbs().maxCoeff() == 0.0;
    if (!known[i] && !(P(i, i) > 0.0)) diagonal_ok = false;
    if (!(s[i] > 0.0)) s[i] = 1.0;
  }
  const Vec s_inv = s.cwiseInverse();
  Mat C = s_inv.asDiagonal() * P * s_inv.asDiagonal();
  for (int i = 0; i < N; ++i) {
    if (known[i]) C(i, i) = 1.0;  // decoupled unit row: neutral for the test and the repair
  }
  if (diagonal_ok) {
    const Eigen::LLT<Mat> llt(C);
    if (llt.info() == Eigen::Success) return CovarianceCheck::kOk;
  }
  const Eigen::SelfAdjointEigenSolver<Mat> eig(C);
  if (eig.info() != Eigen::Success) return CovarianceCheck::kNonFinite;
  const Vec lambda = eig.eigenvalues().cwiseMax(min_eig);
  C = eig.eigenvectors() * lambda.asDiagonal() * eig.eigenvectors().transpose();
  P = s.asDiagonal() * C * s.asDiagonal();
  P = (0.5 * (P + P.transpose())).eval();
  for (int i = 0; i < N; ++i) {
    if (known[i]) {
      P.row(i).setZero();
      P.col(i).setZero();
    }
  }
  return CovarianceCheck::kRepaired;
}

}  // namespace prenav::filter
