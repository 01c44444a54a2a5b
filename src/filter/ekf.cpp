#include <prenav/filter/ekf.hpp>
#include <prenav/filter/health.hpp>
#include <prenav/filter/model.hpp>
#include <prenav/geo/earth.hpp>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>

namespace prenav::filter {

namespace {

Mat3 C_e_n_at(const Vec3& p_e) {
  const geo::Lla lla = geo::ecef_to_lla(p_e);
  return geo::C_e_n(lla.lat_rad, lla.lon_rad);
}

}  // namespace

RelativeNavFilter::RelativeNavFilter(const FilterConfig& config, const NominalState& initial,
                                     const Mat24& P0)
    : config_(config),
      q_psd_(config.noise_psd()),
      period_s_(1.0 / config.filter_rate_hz),
      vx_ref_m_per_s_(config.lead.vx_ref_m_per_s > 0.0 ? config.lead.vx_ref_m_per_s
                                                       : initial.lead.v_L_L.x()),
      x_(initial),
      ins_(initial.wing),
      P_(0.5 * (P0 + P0.transpose())),
      consider_(config.consider.active()),
      P_cc_(config.consider.covariance()),
      C_e_n_(C_e_n_at(initial.wing.p_eb_e)) {
  consider_decay_per_s_.segment<6>(cx::kPoseBias)
      .setConstant(1.0 / config.consider.pose_bias_tau_s);
}

RelativeNavFilter::RelativeNavFilter(const FilterConfig& config, const NominalState& initial)
    : RelativeNavFilter(config, initial, config.initial_covariance()) {}

void RelativeNavFilter::propagate(const ins::ImuSample& imu) {
  const double dt = imu.dt_s;
  // (3.1)-(3.2): remove the estimated biases, held over the sample.
  ins::ImuSample corrected = imu;
  corrected.dtheta_ib_b -= x_.gyro_bias_b * dt;
  corrected.dv_ib_b -= x_.accel_bias_b * dt;
  dv_n_sum_.noalias() += C_e_n_ * (x_.wing.C_b_e * corrected.dv_ib_b);

  x_.wing = ins_.step(corrected);
  // Bias estimates follow the mean of their Gauss-Markov models (3.3)-(3.4).
  x_.accel_bias_b *= std::exp(-dt / config_.imu.accel_bias_time_constant_s);
  x_.gyro_bias_b *= std::exp(-dt / config_.imu.gyro_bias_time_constant_s);
  propagate_lead(x_.lead, config_.lead, vx_ref_m_per_s_, dt);
  x_.lead.t_s = x_.wing.t_s;

  pending_dt_s_ += dt;
  // A period is complete when within a millionth of it (sums of dt round).
  if (pending_dt_s_ >= period_s_ * (1.0 - 1e-6)) propagate_covariance();
}

void RelativeNavFilter::propagate_covariance() {
  if (pending_dt_s_ <= 0.0) return;
  const Vec3 f_ib_n = dv_n_sum_ / pending_dt_s_;
  Mat24 F;
  Mat24x18 G;
  error_dynamics(x_, f_ib_n, config_, F, G);
  Mat24 Phi;
  Mat24 Qd;
  van_loan(F, G, q_psd_, pending_dt_s_, Phi, Qd);
  Mat24 PhiP;
  PhiP.noalias() = Phi * P_;
  P_.noalias() = PhiP * Phi.transpose();
  P_ += Qd;
  if (config_.second_order_lead_velocity) {
    // DEVIATION from (3.20), which is first order: the lead's velocity rotated by its attitude
    // error has a second-order part a (model.hpp) that persists while the attitude error does,
    // so the position it drifts grows as a t since the last update (when a frame last fixed
    // the position): the second moment a a^T (t1^2 - t0^2) over this step. At a tracking
    // attitude sigma of 0.1 deg it is 3e-4 m/s, nothing; from Table 4.2's 5 deg heading, a
    // metre in the first second, which a frame must not blame on the lead's velocity.
    const Mat3 m2 = lead_velocity_second_order_moment(x_, P_.block<3, 3>(ix::kAttL, ix::kAttL));
    const double t0 = unaided_s_, t1 = unaided_s_ + pending_dt_s_;
    P_.block<3, 3>(ix::kPosL, ix::kPosL) += (t1 * t1 - t0 * t0) * m2;
    unaided_s_ = t1;
  }
  for (int k = 0; k < n_separations_; ++k) {
    const Mat24x6 L = L_sep_[static_cast<std::size_t>(k)];
    L_sep_[static_cast<std::size_t>(k)].noalias() = Phi * L;
  }
  if (consider_) {
    // The consider parameters are constants but the pose bias, a Gauss-Markov: decay D and its
    // driving noise sigma^2 (1 - D^2) (exact discretisation).
    const VecC D = (-consider_decay_per_s_ * pending_dt_s_).array().exp().matrix();
    const Mat24xC PhiX = Phi * P_xc_;
    P_xc_.noalias() = PhiX * D.asDiagonal();
    P_cc_ = D.asDiagonal() * P_cc_ * D.asDiagonal();
    const MatC C0 = config_.consider.covariance();
    P_cc_.diagonal() += (C0.diagonal().array() * (1.0 - D.array().square())).matrix();
  }
  enforce_covariance();
  pending_dt_s_ = 0.0;
  dv_n_sum_.setZero();
  C_e_n_ = C_e_n_at(x_.wing.p_eb_e);
}

namespace {

// The innovation z [-] h(x), S = H P H^T + R and, where S is positive definite, the NIS; returns
// S's Cholesky factor. update() and evaluate() share it, so the gate sees bit for bit the NIS
// that update() computes.
// With consider parameters (Schmidt-Kalman), the innovation covariance and the gain's cross
// term include them: with X = P_xc and C = P_cc,
//   S = H P H^T + H X B^T + B X^T H^T + B C B^T + R,   K = (P H^T + X B^T) S^-1,
// so HP carries (H P + B X^T) - the transposed numerator of K.
Eigen::LLT<Mat6> innovate(const Mat6x24& Hx, const Mat24& P, const Mat24xC* X, const MatC* C,
                          const geo::RelativePose& predicted, const geo::RelativePoseMeasurement& z,
                          Mat6x24& HP, UpdateResult& result) {
  result.innovation = z.pose.boxminus(predicted);
  HP.noalias() = Hx * P;
  if (X != nullptr) HP.noalias() += z.B * X->transpose();
  result.S.noalias() = HP * Hx.transpose();
  if (X != nullptr) {
    const Mat6xC HXC = Hx * *X + z.B * *C;  // (H X + B C)
    result.S.noalias() += HXC * z.B.transpose();
  }
  result.S += z.R;
  result.S = 0.5 * (result.S + result.S.transpose()).eval();
  Eigen::LLT<Mat6> llt(result.S);
  if (llt.info() == Eigen::Success) {
    result.nis = result.innovation.dot(llt.solve(result.innovation));
  }
  return llt;
}

}  // namespace

UpdateResult RelativeNavFilter::update(const geo::RelativePoseMeasurement& z) {
  propagate_covariance();
  UpdateResult result;
  // Iterated EKF (Gauss-Newton on the MAP cost, Bell & Cathey 1993) where the update is
  // nonlinear: after a step dx_{i+1} = K_i (z [-] h(x_i) + H_i dx_i) (x_i = x- [+] dx_i), the
  // residual at the new estimate is compared with the one the linearisation promised; while
  // they differ by more than 0.1 measurement sigma (Mahalanobis in R), h is relinearised
  // there and the step solved again. A measurement far from the prediction (acquisition:
  // metres and degrees) is so not applied through the prior's linearisation alone - that
  // leaves a second-order error that the collapsed P calls many sigmas. Without the test
  // failing the update is the EKF update (2.18). result's innovation, S and NIS are the
  // prior's (the gate's, evaluate()).
  const NominalState x_prior = x_;
  Vec24 dx = Vec24::Zero();
  Mat6x24 Hx = measurement_jacobian(x_prior, config_.camera);
  Mat6x24 HP;
  const Mat24xC* X = consider_ ? &P_xc_ : nullptr;
  const MatC* C = consider_ ? &P_cc_ : nullptr;
  Eigen::LLT<Mat6> llt = innovate(Hx, P_, X, C, predicted_measurement(), z, HP, result);
  if (llt.info() != Eigen::Success) return result;
  Mat24x6 K = llt.solve(HP).transpose();  // K = P H^T S^-1 = (S^-1 H P)^T (2.18)
  Vec6 r = result.innovation;             // z [-] h(x_i)
  Vec24 dx_next = K * r;
  const Eigen::LLT<Mat6> R_llt(z.R);
  for (int it = 1; it < config_.update_iterations && R_llt.info() == Eigen::Success; ++it) {
    const NominalState x_next = boxplus(x_prior, dx_next);
    const Vec6 r_next = z.pose.boxminus(relative_pose(x_next.wing, x_next.lead, config_.camera));
    const Vec6 nonlinear = r_next - (r - Hx * (dx_next - dx));
    if (nonlinear.dot(R_llt.solve(nonlinear)) < 0.01) break;  // linear to 0.1 sigma
    dx = dx_next;
    r = r_next;
    Hx = measurement_jacobian(x_next, config_.camera);
    HP.noalias() = Hx * P_;
    if (consider_) HP.noalias() += z.B * P_xc_.transpose();
    Mat6 S;
    S.noalias() = HP * Hx.transpose();
    if (consider_) {
      const Mat6xC HXC = Hx * P_xc_ + z.B * P_cc_;
      S.noalias() += HXC * z.B.transpose();
    }
    S += z.R;
    S = 0.5 * (S + S.transpose()).eval();
    llt.compute(S);
    if (llt.info() != Eigen::Success) break;  // keep the last good step
    K = llt.solve(HP).transpose();
    dx_next = K * (r + Hx * dx);
  }
  dx = dx_next;

  // Joseph form with the last linearisation: P+ = (I - K H) P (I - K H)^T + K R K^T,
  // symmetric and PSD by construction.
  Mat24 IKH = -K * Hx;
  IKH.diagonal().array() += 1.0;
  Mat24 tmp;
  tmp.noalias() = IKH * P_;
  if (consider_) {
    // The augmented Joseph form with the consider rows of K zero:
    //   [P X; X^T C]+ = M [P X; X^T C] M^T + K R K^T,  M = [I - K H, -K B; 0, I]:
    // P+ = ((I - KH) P - K B X^T)(I - KH)^T - ((I - KH) X - K B C)(K B)^T + K R K^T,
    // X+ = (I - KH) X - K B C, C unchanged.
    const Mat24xC KB = K * z.B;
    tmp.noalias() -= KB * P_xc_.transpose();
    Mat24xC X_next = IKH * P_xc_;
    X_next.noalias() -= KB * P_cc_;
    P_.noalias() = tmp * IKH.transpose();
    P_.noalias() -= X_next * KB.transpose();
    P_xc_ = X_next;
  } else {
    P_.noalias() = tmp * IKH.transpose();
  }
  Mat24x6 KR;
  KR.noalias() = K * z.R;
  P_.noalias() += KR * K.transpose();
  enforce_covariance();
  // The newest fault hypothesis: a fault f in z moves the state by K f, and the gate saw it
  // in the prior's metric S: with f = S^(1/2) u, the map of unit-metric faults is K S^(1/2).
  const Eigen::LLT<Mat6> S_llt(result.S);
  if (S_llt.info() == Eigen::Success) update_separations(IKH, K * S_llt.matrixL().toDenseMatrix());

  // Feedback and reset: the estimated error goes into the nominal and the error state's mean
  // returns to zero. The reset's Jacobian is I to first order (for psi it is
  // I - [dpsi x] / 2, a correction of the order of the update squared), so P is kept.
  x_ = boxplus(x_prior, dx);
  ins_.set_state(x_.wing);
  C_e_n_ = C_e_n_at(x_.wing.p_eb_e);
  unaided_s_ = 0.0;
  result.applied = true;
  return result;
}

UpdateResult RelativeNavFilter::evaluate(const geo::RelativePoseMeasurement& z) {
  propagate_covariance();
  UpdateResult result;
  Mat6x24 HP;
  innovate(measurement_jacobian(x_, config_.camera), P_, consider_ ? &P_xc_ : nullptr,
           consider_ ? &P_cc_ : nullptr, predicted_measurement(), z, HP, result);
  return result;
}

void RelativeNavFilter::snapshot(Snapshot& out) const {
  out.x = x_;
  out.ins_history = ins_.history();
  out.P = P_;
  out.P_xc = P_xc_;
  out.P_cc = P_cc_;
  out.pending_dt_s = pending_dt_s_;
  out.unaided_s = unaided_s_;
  out.dv_n_sum = dv_n_sum_;
  out.C_e_n = C_e_n_;
  out.covariance_repairs = covariance_repairs_;
  out.covariance_finite = covariance_finite_;
  out.L_sep = L_sep_;
  out.n_separations = n_separations_;
}

void RelativeNavFilter::restore(const Snapshot& s) {
  x_ = s.x;
  ins_.restore(s.x.wing, s.ins_history);
  P_ = s.P;
  P_xc_ = s.P_xc;
  P_cc_ = s.P_cc;
  pending_dt_s_ = s.pending_dt_s;
  unaided_s_ = s.unaided_s;
  dv_n_sum_ = s.dv_n_sum;
  C_e_n_ = s.C_e_n;
  covariance_repairs_ = s.covariance_repairs;
  covariance_finite_ = s.covariance_finite;
  L_sep_ = s.L_sep;
  n_separations_ = s.n_separations;
}

void RelativeNavFilter::inflate_covariance(double factor) {
  if (!(factor >= 1.0)) return;  // never shrink: that would be overconfidence by fiat
  P_ *= factor;
  // The augmented covariance scaled in the state's rows and columns only (PSD kept).
  if (consider_) P_xc_ *= std::sqrt(factor);
  // The separations are the state's too: their sigmas widen with it.
  for (int k = 0; k < n_separations_; ++k) L_sep_[static_cast<std::size_t>(k)] *= std::sqrt(factor);
}

void RelativeNavFilter::widen_covariance(const Mat24& dP) {
  if (!dP.allFinite() || (dP.diagonal().array() < 0.0).any()) return;
  P_ += 0.5 * (dP + dP.transpose());
  enforce_covariance();
}

void RelativeNavFilter::update_separations(const Mat24& IKH, const Mat24x6& L_new) {
  // Older hypotheses: both solutions applied this measurement.
  for (int k = 0; k < n_separations_; ++k) {
    const Mat24x6 L = L_sep_[static_cast<std::size_t>(k)];
    L_sep_[static_cast<std::size_t>(k)].noalias() = IKH * L;
  }
  for (int k = std::min(n_separations_, kMaxFaultHypotheses - 1); k > 0; --k) {
    L_sep_[static_cast<std::size_t>(k)] = L_sep_[static_cast<std::size_t>(k - 1)];
  }
  L_sep_[0] = L_new;
  n_separations_ = std::min(n_separations_ + 1, kMaxFaultHypotheses);
}

void RelativeNavFilter::enforce_covariance() {
  // Joseph form and symmetrisation keep P symmetric PSD in exact arithmetic; round-off after
  // many tight updates can still push an eigenvalue below zero, which this repairs.
  switch (enforce_symmetric_pd(P_)) {
    case CovarianceCheck::kOk:
      break;
    case CovarianceCheck::kRepaired:
      ++covariance_repairs_;
      break;
    case CovarianceCheck::kNonFinite:
      covariance_finite_ = false;
      break;
  }
}

RelativeNavSolution RelativeNavFilter::state() const {
  RelativeNavSolution s = relative_solution(x_);
  const Mat6x24 JW = relative_jacobian_W(x_);
  const Mat6x24 Jn = relative_jacobian_n(x_);
  s.cov_W.noalias() = JW * P_ * JW.transpose();
  s.cov_n.noalias() = Jn * P_ * Jn.transpose();
  return s;
}

geo::RelativePose RelativeNavFilter::predicted_measurement() const {
  return relative_pose(x_.wing, x_.lead, config_.camera);
}

Mat6 RelativeNavFilter::measurement_covariance_prior() {
  propagate_covariance();
  const Mat6x24 Hx = H();
  Mat6 S;
  S.noalias() = Hx * P_ * Hx.transpose();
  return S;
}

Mat6x24 RelativeNavFilter::H() const { return measurement_jacobian(x_, config_.camera); }

}  // namespace prenav::filter
