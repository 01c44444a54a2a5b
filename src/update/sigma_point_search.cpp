#include <prenav/update/curve_fit.hpp>

#include "search.hpp"
#include <algorithm>
#include <cmath>
#include <limits>

namespace prenav::update::detail {

// ---- sigma points and a separable quadratic hypersurface (section 5.2.2) -------------

UpdateResult sigma_point_search(const Context& ctx, PoseRenderer& renderer, UpdateResult r) {
  const SigmaPointConfig& sp = ctx.cfg.sigma_point;
  const vision::MetricConfig& metric = ctx.cfg.metric;
  const cv::Size size = renderer.tile_size();
  const int n_pixels = size.area();
  const vision::FeatureImage ref = reference_feature(ctx.frame_gray, size, metric);
  const double gamma = std::sqrt(kDof + sp.kappa);

  RelativePose x = ctx.prior;
  Mat6 L = ctx.L;
  RelativePose x_acc = x;
  double c_acc = std::numeric_limits<double>::infinity();
  Vec6 curvature = Vec6::Zero();  // whitened, of the last accepted fit
  Mat6 L_fit = L;
  bool converged = false;
  for (int it = 0; it < sp.max_iterations; ++it) {
    const std::vector<RelativePose> poses = pattern(ctx.pivot, x, gamma * L);
    const std::vector<cv::Mat> tiles = renderer.render(poses);
    ++r.render_calls;
    r.tiles_rendered += static_cast<int>(poses.size());
    ++r.iterations;
    const std::vector<double> scores = vision::score_tiles(tiles, ref, metric);
    if (std::isinf(scores[0])) return empty_nominal(std::move(r), scores, it == 0);
    if (scores[0] > c_acc) {
      // The jump made things worse: return to the best point with half the spread.
      x = x_acc;
      L *= 0.5;
      continue;
    }
    x_acc = x;
    c_acc = scores[0];
    // The separable quadratic through the 13 scores (1 + 6 slopes + 6 curvatures, exactly
    // determined), in whitened coordinates u (delta = L u), and its minimum.
    Vec6 u = Vec6::Zero();
    for (int k = 0; k < kDof; ++k) {
      const double cp = scores[1 + 2 * k], cm = scores[2 + 2 * k];
      if (std::isinf(cp) || std::isinf(cm)) {
        curvature(k) = 0.0;
        continue;
      }
      const AxisQuadratic q = axis_quadratic(cm, scores[0], cp, gamma);
      curvature(k) = q.k;
      if (q.k > 0.0) {
        u(k) = std::clamp(-q.g / q.k, -gamma, gamma);
      } else if (cp != cm) {
        u(k) = cp < cm ? gamma : -gamma;
      }
    }
    L_fit = L;
    const Vec6 delta = L * u;
    x = ctx.pivot.plus(x_acc, delta);
    if ((delta.cwiseAbs().array() < sp.step_tolerance * sp.fd_step.array()).all()) {
      converged = true;
      break;
    }
    // The next spread follows the step: a short step means the minimum is near.
    Vec6 shrink;
    for (int k = 0; k < kDof; ++k) {
      shrink(k) = std::clamp(2.0 * std::abs(u(k)) / gamma, sp.min_shrink, 1.0);
    }
    L = L * shrink.asDiagonal();
  }
  r.final_score = c_acc;
  r.correlation = normalised(metric.metric) ? correlation_of(c_acc, n_pixels) : NAN;
  if (!converged) {
    return failure(std::move(r), UpdateStatus::kIterationCap,
                   "the sigma-point search did not converge within " +
                       std::to_string(sp.max_iterations) + " iterations");
  }
  // Curvature k of the sum of squared residuals -> variance 2 sigma^2 / k per whitened axis.
  const double sigma2 = c_acc / n_pixels;
  Vec6 var_w;
  for (int k = 0; k < kDof; ++k) {
    // A flat or concave axis at the end: all the search knows is that the minimum lies
    // within the last spread.
    var_w(k) = curvature(k) > 0.0
                   ? 2.0 * sigma2 * correlation_area(metric.blur_sigma_px) / curvature(k)
                   : gamma * gamma;
  }
  const Mat6 R = L_fit * var_w.asDiagonal() * L_fit.transpose();
  return finish(std::move(r), x, R, ctx.pivot, ctx.cfg, ctx.t_s);
}

}  // namespace prenav::update::detail
