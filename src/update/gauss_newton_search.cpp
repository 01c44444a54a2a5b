#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include "search.hpp"
#include <cmath>

namespace prenav::update::detail {

// The chord method (GaussNewtonConfig::tracking_reuse_jacobian) keeps a Jacobian for steps up
// to this many difference steps.
constexpr double kChordMaxStep = 1.0;

// ---- Gauss-Newton / Levenberg-Marquardt on the per-pixel residuals -------------------

// The first level the search needs (see GaussNewtonConfig::start_basin_fd_steps): the finest
// whose basin, start_basin_fd_steps difference steps of that level, holds the prior's sigmas.
std::size_t gauss_newton_start_level(const GaussNewtonConfig& gn, const Mat6& P_pivot,
                                     const std::vector<PoseRenderer*>& levels) {
  if (!(gn.start_basin_fd_steps > 0.0)) return 0;
  const double spread = (P_pivot.diagonal().cwiseSqrt().array() / gn.fd_step.array()).maxCoeff();
  for (std::size_t li = levels.size(); li-- > 0;) {
    if (spread <= gn.start_basin_fd_steps * levels[li]->downscale()) return li;
  }
  return 0;
}

UpdateResult gauss_newton_search(const Context& ctx, const std::vector<PoseRenderer*>& levels,
                                 UpdateResult r) {
  const GaussNewtonConfig& gn = ctx.cfg.gauss_newton;
  const Vec6 max_step = gn.max_step_sigma * ctx.P.diagonal().cwiseSqrt();
  vision::MetricConfig metric = ctx.cfg.metric;
  RelativePose x = ctx.prior;
  if (wide_prior(gn, ctx.P)) {
    x = moment_prealign(ctx, *levels.front(), &r);
  }
  Mat6 A_final = Mat6::Zero();
  double c_final = 0.0;
  int n_final = 0;
  bool first = true;
  const std::size_t start = gauss_newton_start_level(gn, ctx.P, levels);
  const bool one_sided = !gn.central_differences;
  // Tracking (the prior needs no coarse level): the chord method, see tracking_reuse_jacobian.
  const bool reuse_jacobian = gn.tracking_reuse_jacobian && start > 0;
  FeatureJacobian J;
  for (std::size_t li = start; li < levels.size(); ++li) {
    PoseRenderer& renderer = *levels[li];
    const cv::Size size = renderer.tile_size();
    const int n_pixels = size.area();
    metric.blur_sigma_px = gn.blur_sigma_px[li];
    const vision::FeatureImage ref = reference_feature(ctx.frame_gray, size, metric);
    const Vec6 h = gn.fd_step * static_cast<double>(renderer.downscale());
    const bool last_level = li + 1 == levels.size();
    J.resize(kDof, n_pixels);

    double lambda = gn.lambda0;
    bool have_model = false;
    RelativePose x_acc = x;
    double c_acc = 0.0;
    Mat6 A = Mat6::Zero();
    Vec6 g = Vec6::Zero();
    bool converged = false;
    double last_step_in_h = 1e9;
    auto solve = [&]() {
      Mat6 M = A;
      M.diagonal() += lambda * A.diagonal();
      Vec6 step = M.ldlt().solve(-g);
      if (!step.allFinite()) step.setZero();
      return step.cwiseMax(-max_step).cwiseMin(max_step).eval();
    };
    bool fresh_jacobian = true;  // this iteration renders the difference pattern
    const int max_iterations = gn.max_iterations[li] * (reuse_jacobian ? 2 : 1);
    for (int it = 0; it < max_iterations; ++it) {
      const std::vector<RelativePose> poses = fresh_jacobian
                                                  ? pattern(ctx.pivot, x, h.asDiagonal(), one_sided)
                                                  : std::vector<RelativePose>{x};
      const std::vector<cv::Mat> tiles = renderer.render(poses);
      ++r.render_calls;
      r.tiles_rendered += static_cast<int>(poses.size());
      ++r.iterations;
      std::vector<vision::FeatureImage> f;
      const std::vector<double> scores = vision::score_tiles(tiles, ref, metric, &f);
      if (std::isinf(scores[0])) return empty_nominal(std::move(r), scores, first);
      first = false;
      const double c0 = scores[0];
      if (have_model && c0 > c_acc) {
        // Worse than the last accepted point: back off, more damping, no new Jacobian.
        lambda *= 10.0;
        // No descent left (or, on a coarse level, at its resolution's noise floor already):
        // the minimum of this level is here.
        // On the finest level a rejected step shorter than the difference step is the
        // rasterisation's noise floor: the minimum is here too.
        if (lambda > 1e6 || !last_level || last_step_in_h < 1.0) {
          x = x_acc;
          converged = true;
          break;
        }
        if (!fresh_jacobian) {  // the kept Jacobian misled: a fresh one at the accepted point
          lambda /= 10.0;
          x = x_acc;
          have_model = false;
          fresh_jacobian = true;
          continue;
        }
        const Vec6 retry = solve();
        last_step_in_h = (retry.cwiseAbs().array() / h.array()).maxCoeff();
        x = ctx.pivot.plus(x_acc, retry);
        continue;
      }
      x_acc = x;
      c_acc = c0;
      lambda = std::max(lambda * 0.1, 1e-7);
      const auto f0 = pixels(f[0].data);
      if (!fresh_jacobian) {
        // The chord step: the kept J (and J^T J), the new residual.
        const Eigen::RowVectorXf r0 = f0 - pixels(ref.data);
        g = (J * r0.transpose()).cast<double>();
      } else {
        difference_jacobian(f, one_sided, h, J);
        const Eigen::RowVectorXf r0 = f0 - pixels(ref.data);
        A = (J * J.transpose()).cast<double>();
        g = (J * r0.transpose()).cast<double>();
      }
      have_model = true;
      const Vec6 step = solve();
      last_step_in_h = (step.cwiseAbs().array() / h.array()).maxCoeff();
      // Keep the Jacobian once the steps are below the difference step (it hardly changes
      // over such a step); a longer one gets a fresh Jacobian at its end.
      fresh_jacobian = !reuse_jacobian || !last_level || last_step_in_h > kChordMaxStep;
      x = ctx.pivot.plus(x_acc, step);
      const double tol = last_level ? gn.step_tolerance : gn.coarse_step_tolerance;
      if ((step.cwiseAbs().array() < tol * h.array()).all()) {
        converged = true;
        break;
      }
    }
    if (!converged && last_level) {
      r.final_score = c_acc;
      return failure(std::move(r), UpdateStatus::kIterationCap,
                     "Gauss-Newton did not converge within " +
                         std::to_string(gn.max_iterations[li]) + " iterations at full resolution");
    }
    A_final = A;
    c_final = c_acc;
    n_final = n_pixels;
  }
  r.final_score = c_final;
  r.correlation = normalised(metric.metric) ? correlation_of(c_final, n_final) : NAN;
  // R = k sigma_r^2 (J^T J)^-1 plus the floor (finish()), sigma_r^2 the final residual's
  // variance plus min_residual_sigma^2: the sensor's noise and the rasterisation's error are
  // independent, so their variances add.
  // Calibration (30 tracking updates each at pre-contact and contact, noise-free and with 2%
  // sensor noise, seeds 7-10 of test/update/calibration.hpp; error = measured pose boxminus
  // the pose the frame was rendered at): a noise-free synthetic match leaves a residual of
  // ~0.008 while its errors are rasterisation errors of 1.4-4.2 mm and 0.003-0.008 deg RMS per
  // axis; the old R (the residual alone plus a 5 mm / 1 cm / 0.01 deg floor) gave mean
  // e^T R^-1 e of 1.87, 0.66, 1.92, 0.78 (chi2(6): 6). With a residual floor of 0.06
  // (normalised intensity) and a floor of 1 mm / 2 mm / 0.002 deg: 8.20, 3.59, 8.79, 4.35,
  // mean 6.23. That floor was the larger of the two, not their sum, until validation on other
  // seeds and poses (r_calibration_test) showed the noise (residual 0.033-0.038) missing from
  // R: pooled 6.83, above its band [5.23, 6.77]; with the sum 5.86.
  const double sigma2 =
      c_final / std::max(1, n_final - kDof) + gn.min_residual_sigma * gn.min_residual_sigma;
  Eigen::FullPivLU<Mat6> lu(A_final);
  if (!lu.isInvertible()) {
    return failure(std::move(r), UpdateStatus::kUnobservable,
                   "J^T J is singular at the final pose: the frame does not constrain every "
                   "degree of freedom");
  }
  const Mat6 R = correlation_area(gn.blur_sigma_px.back()) * sigma2 * lu.inverse();
  return finish(std::move(r), x, R, ctx.pivot, ctx.cfg, ctx.t_s);
}

}  // namespace prenav::update::detail
