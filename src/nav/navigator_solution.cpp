// RelativeNavigator's solution and health, from a filter and its integrity monitor.
#include "navigator_impl.hpp"
#include <array>
#include <cstddef>

namespace prenav::nav {

// ---- solution and health ------------------------------------------------------------------

void RelativeNavigator::Impl::refresh_health() {
  health.counts = monitor.counts();
  health.consecutive_rejections = monitor.consecutive_rejections();
  health.reacquiring = monitor.reacquiring();
  health.reacquisitions = monitor.counts().reacquired + monitor.counts().reinitialised;
  health.covariance_repairs = filter.covariance_repairs();
  health.covariance_finite = filter.covariance_finite();
  const double since = health.last_accepted_t_s < 0.0 ? t_s - t0_s + config.vision_timeout_s
                                                      : t_s - health.last_accepted_t_s;
  health.vision_ok = since <= config.vision_timeout_s;
  health.vision_degraded_s = health.vision_ok ? 0.0 : since - config.vision_timeout_s;
}

// The solution of (f, m) with its covariance stepped to f's last sample, f unchanged.
Solution RelativeNavigator::Impl::solution_now(const filter::RelativeNavFilter& f,
                                               const filter::IntegrityMonitor& m) {
  f.snapshot(query_snapshot);
  query.restore(query_snapshot);
  query.propagate_covariance();
  return make_solution(query, m);
}

Solution RelativeNavigator::Impl::make_solution(const filter::RelativeNavFilter& f,
                                                const filter::IntegrityMonitor& m) const {
  Solution s;
  const filter::NominalState& x = f.nominal();
  s.t_s = x.wing.t_s;
  s.covariance_t_s = f.covariance_time_s();
  s.relative = f.state();
  s.camera = f.predicted_measurement();
  const filter::Mat6x24 H = f.H();
  s.cov_camera.noalias() = H * f.covariance() * H.transpose();
  s.v_L_L_m_per_s = x.lead.v_L_L;
  s.cov_v_L_L = f.covariance().block<3, 3>(filter::ix::kVelL, filter::ix::kVelL);
  s.v_L_n_m_per_s = s.relative.C_L_n * x.lead.v_L_L;
  s.v_LW_W_m_per_s = filter::relative_velocity_W(x);
  const Eigen::Matrix<double, 3, filter::kStateDim> J = filter::relative_velocity_jacobian_W(x);
  s.cov_v_LW_W.noalias() = J * f.covariance() * J.transpose();
  s.health = health;
  s.health.counts = m.counts();
  // Protection levels: the fault hypotheses' separations mapped to the relative pose in W.
  const filter::Mat6x24 JW = filter::relative_jacobian_W(x);
  std::array<geo::Mat6, filter::RelativeNavFilter::kMaxFaultHypotheses> sep;
  for (int k = 0; k < f.fault_hypotheses(); ++k) {
    const geo::Mat6 G = JW * f.separation_factor(k);
    sep[static_cast<std::size_t>(k)].noalias() = G * G.transpose();
  }
  s.integrity.pl = protection.levels(s.relative.cov_W, sep.data(), f.fault_hypotheses());
  s.integrity.phase = phase;
  s.integrity.alert_limit_m = config.alert_limits.of(phase);
  s.integrity.alert = !s.integrity.pl.finite() || !f.covariance_finite() ||
                      s.integrity.pl.radial_m > s.integrity.alert_limit_m || m.reacquiring();
  return s;
}

}  // namespace prenav::nav
