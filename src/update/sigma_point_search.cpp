#include <Eigen/Dense>

#include "search.hpp"
#include <algorithm>
#include <cmath>
#include <limits>

namespace prenav::update::detail {

// ---- sigma points and the normal equations they span (section 5.2.2) ----------------
//
// 5.2.2 fits a separable quadratic through the 13 scores (1 + 6 slopes + 6 curvatures) and
// steps to its minimum axis by axis. The pose's axes are strongly coupled in the image (a
// lateral offset looks like a yaw), so that step ignores the cross terms of the cost: from a
// tracking prior of 3 cm / 0.05 deg it ended 1.2-1.9 cm / 0.02-0.04 deg off after up to 60
// iterations, with an R from the axes' curvatures alone that was 15-20x too tight in sigma
// (mean e^T R^-1 e 775 and 806 for 6; test/update/sigma_point_search_test.cpp). The same 13
// tiles give more than the scores: their feature images are central differences of the image
// along the sigma points' axes (a statistical linearisation over the prior's spread, as the
// unscented transform's), so each iteration solves the full 6x6 normal equations in the
// whitened coordinates u (delta = L u) and R is sigma_r^2 (J^T J)^-1 with its cross terms.

UpdateResult sigma_point_search(const Context& ctx, PoseRenderer& renderer, UpdateResult r) {
  const SigmaPointConfig& sp = ctx.cfg.sigma_point;
  const vision::MetricConfig& metric = ctx.cfg.metric;
  const cv::Size size = renderer.tile_size();
  const int n_pixels = size.area();
  const vision::FeatureImage ref = reference_feature(ctx.frame_gray, size, metric);
  const double gamma = std::sqrt(kDof + sp.kappa);
  const Vec6 h_w = Vec6::Constant(gamma);  // the sigma points, in whitened units

  RelativePose x = ctx.prior;
  // The spread: the prior's sigma points, but at least the difference step along each axis.
  // Over less, the differences are the rasteriser's edge noise (a tracking prior of 3 cm /
  // 0.05 deg spreads z over 5 cm where depth needs 20 cm): with the prior's spread alone the
  // pre-contact error was 2x and e^T R^-1 e 15 for 6 (contact 4.8).
  Mat6 L = ctx.L;
  for (int k = 0; k < kDof; ++k) L.col(k) *= std::max(1.0, sp.fd_step(k) / (gamma * L(k, k)));
  RelativePose x_acc = x;
  double c_acc = std::numeric_limits<double>::infinity();
  Mat6 A_fit = Mat6::Zero();  // J^T J (whitened) of the last accepted point, and its L
  Mat6 L_fit = L;
  FeatureJacobian J;
  Vec6 last_delta = Vec6::Constant(std::numeric_limits<double>::infinity());
  bool converged = false;
  for (int it = 0; it < sp.max_iterations; ++it) {
    const std::vector<RelativePose> poses = pattern(ctx.pivot, x, gamma * L);
    const std::vector<cv::Mat> tiles = renderer.render(poses);
    ++r.render_calls;
    r.tiles_rendered += static_cast<int>(poses.size());
    ++r.iterations;
    std::vector<vision::FeatureImage> f;
    const std::vector<double> scores = vision::score_tiles(tiles, ref, metric, &f);
    if (std::isinf(scores[0])) return empty_nominal(std::move(r), scores, it == 0);
    if (scores[0] > c_acc) {
      // The jump made things worse. After a step shorter than the difference step that is
      // the rasterisation's noise floor (as in the Gauss-Newton search): the minimum is the
      // best point. Otherwise return to it with half the spread.
      x = x_acc;
      if ((last_delta.cwiseAbs().array() < sp.fd_step.array()).all()) {
        converged = true;
        break;
      }
      L *= 0.5;
      continue;
    }
    x_acc = x;
    c_acc = scores[0];
    difference_jacobian(f, false, h_w, J);
    const Eigen::RowVectorXf r0 = pixels(f[0].data) - pixels(ref.data);
    A_fit = (J * J.transpose()).cast<double>();
    const Vec6 g = (J * r0.transpose()).cast<double>();
    L_fit = L;
    Vec6 u = A_fit.ldlt().solve(-g);
    if (!u.allFinite()) u.setZero();
    // The linearisation holds over the sigma points' spread, no further.
    u = u.cwiseMax(-h_w).cwiseMin(h_w);
    const Vec6 delta = L * u;
    last_delta = delta;
    x = ctx.pivot.plus(x_acc, delta);
    if ((delta.cwiseAbs().array() < sp.step_tolerance * sp.fd_step.array()).all()) {
      converged = true;
      break;
    }
    // The next spread follows the step (a short step means the minimum is near), but not
    // below the difference step (measured: shrinking to 0.3 per iteration regardless left
    // 2-3x the error of a spread kept at the prior's).
    Vec6 shrink;
    for (int k = 0; k < kDof; ++k) {
      const double floor = std::min(1.0, sp.fd_step(k) / (gamma * L(k, k)));
      shrink(k) = std::clamp(2.0 * std::abs(u(k)) / gamma, std::max(sp.min_shrink, floor), 1.0);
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
  // R = k sigma_r^2 (J^T J)^-1 in whitened coordinates, back through L, plus the floor
  // (finish()); sigma_r^2 the residual's variance (the sensor's noise) plus
  // min_residual_sigma^2 (the rasterisation's error, which leaves hardly any residual), as in
  // the Gauss-Newton search.
  Eigen::FullPivLU<Mat6> lu(A_fit);
  if (!lu.isInvertible()) {
    return failure(std::move(r), UpdateStatus::kUnobservable,
                   "J^T J of the sigma points is singular: the frame does not constrain every "
                   "degree of freedom");
  }
  const double sigma2 =
      c_acc / std::max(1, n_pixels - kDof) + sp.min_residual_sigma * sp.min_residual_sigma;
  const Mat6 R =
      correlation_area(metric.blur_sigma_px) * sigma2 * L_fit * lu.inverse() * L_fit.transpose();
  return finish(std::move(r), x, R, ctx.pivot, ctx.cfg, ctx.t_s);
}

}  // namespace prenav::update::detail
