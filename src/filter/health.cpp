#include <prenav/filter/health.hpp>

#include <Eigen/Cholesky>

#include <algorithm>
#include <limits>

namespace prenav::filter {

const char* health_name(UpdateHealth h) { return io::name_of(kUpdateHealthNames, h); }

HealthCounts& HealthCounts::operator+=(const HealthCounts& o) {
  accepted += o.accepted;
  gated += o.gated;
  no_target += o.no_target;
  search_failed += o.search_failed;
  reacquisitions += o.reacquisitions;
  reacquired += o.reacquired;
  reinitialised += o.reinitialised;
  return *this;
}

IntegrityMonitor::IntegrityMonitor(const IntegrityConfig& config) : config_(config) {}

double IntegrityMonitor::prior_inflation() const {
  if (!reacquiring()) return 1.0;
  const int stages =
      1 + (consecutive_rejections_ - config_.reacquire_after) / config_.reacquire_after;
  double f = 1.0;
  for (int i = 0; i < stages && f < config_.max_inflation; ++i) f *= config_.reacquire_inflation;
  return std::min(f, config_.max_inflation);
}

void IntegrityMonitor::record(UpdateHealth h) {
  switch (h) {
    case UpdateHealth::kAccepted:
      ++counts_.accepted;
      consecutive_rejections_ = 0;
      return;
    case UpdateHealth::kGated:
      ++counts_.gated;
      break;
    case UpdateHealth::kNoTarget:
      ++counts_.no_target;
      break;
    case UpdateHealth::kSearchFailed:
      ++counts_.search_failed;
      break;
  }
  ++consecutive_rejections_;
  if (consecutive_rejections_ == config_.reacquire_after) ++counts_.reacquisitions;
}

UpdateHealth IntegrityMonitor::update(RelativeNavFilter& filter,
                                      const geo::RelativePoseMeasurement& z, UpdateResult* result) {
  UpdateResult r = filter.evaluate(z);
  // evaluate() leaves nis at 0 when S has no Cholesky factor; such an S admits no gate.
  Eigen::LLT<Mat6> llt(r.S);
  const bool s_pd = llt.info() == Eigen::Success;
  if (!s_pd) r.nis = std::numeric_limits<double>::infinity();

  UpdateHealth h = UpdateHealth::kGated;
  if (s_pd && passes(r.nis)) {
    r = filter.update(z);
    if (r.applied) h = UpdateHealth::kAccepted;
  } else if (s_pd && reacquiring()) {
    // S = H P H^T + R; the widened gate inflates the prior part only.
    const double lambda = prior_inflation();
    const Mat6 S_wide = lambda * (r.S - z.R) + z.R;
    const Eigen::LLT<Mat6> wide(0.5 * (S_wide + S_wide.transpose()));
    if (wide.info() == Eigen::Success && passes(r.innovation.dot(wide.solve(r.innovation)))) {
      filter.inflate_covariance(lambda);
      r = filter.update(z);
      if (r.applied) {
        h = UpdateHealth::kAccepted;
        ++counts_.reacquired;
      }
    }
  }
  record(h);
  if (result != nullptr) *result = r;
  return h;
}

UpdateHealth IntegrityMonitor::reinitialise(RelativeNavFilter& filter,
                                            const geo::RelativePoseMeasurement& z, const Mat24& dP,
                                            UpdateResult* result) {
  filter.widen_covariance(dP);
  UpdateResult r = filter.evaluate(z);
  const Eigen::LLT<Mat6> llt(r.S);
  UpdateHealth h = UpdateHealth::kGated;
  if (llt.info() == Eigen::Success && passes(r.nis)) {
    r = filter.update(z);
    if (r.applied) {
      h = UpdateHealth::kAccepted;
      ++counts_.reinitialised;
    }
  } else if (llt.info() != Eigen::Success) {
    r.nis = std::numeric_limits<double>::infinity();
  }
  record(h);
  if (result != nullptr) *result = r;
  return h;
}

}  // namespace prenav::filter
