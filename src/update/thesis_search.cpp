#include <prenav/update/curve_fit.hpp>

#include <Eigen/Cholesky>

#include "search.hpp"
#include <cmath>

namespace prenav::update::detail {

// ---- the thesis's search (section 3.2.2) ---------------------------------------------

struct Sample {
  Vec6 u;  // whitened coordinates (units of the Cholesky columns) relative to the prior
  double score;
};

UpdateResult thesis_search(const Context& ctx, PoseRenderer& renderer, UpdateResult r) {
  const ThesisSearchConfig& th = ctx.cfg.thesis;
  vision::MetricConfig metric[2] = {ctx.cfg.metric, ctx.cfg.metric};
  metric[0].metric = th.coarse_metric;
  metric[1].metric = th.fine_metric;
  const cv::Size size = renderer.tile_size();
  vision::FeatureImage ref[2] = {reference_feature(ctx.frame_gray, size, metric[0]),
                                 reference_feature(ctx.frame_gray, size, metric[1])};
  const int n_pixels = size.area();

  RelativePose x = ctx.prior;
  Vec6 u = Vec6::Zero();
  int phase = 0;  // 0: coarse (full Cholesky step), 1: fine (fine_fraction of it)
  double scale = 1.0;
  std::vector<Sample> samples[2];
  bool converged = false;
  double last_score = 0.0;
  for (int it = 0; it < th.max_iterations; ++it) {
    // (3.23): the nominal and x +/- scale * column i of the Cholesky factor, one atlas.
    const std::vector<RelativePose> poses = pattern(ctx.pivot, x, scale * ctx.L);
    const std::vector<cv::Mat> tiles = renderer.render(poses);
    ++r.render_calls;
    r.tiles_rendered += static_cast<int>(poses.size());
    ++r.iterations;
    const std::vector<double> scores = vision::score_tiles(tiles, ref[phase], metric[phase]);
    if (std::isinf(scores[0])) return empty_nominal(std::move(r), scores, it == 0);
    last_score = scores[0];
    samples[phase].push_back({u, scores[0]});
    int best = 0;
    for (int k = 0; k < kDof; ++k) {
      for (int sign = 0; sign < 2; ++sign) {
        const int i = 1 + 2 * k + sign;
        Vec6 ui = u;
        ui(k) += sign == 0 ? scale : -scale;
        if (std::isfinite(scores[i])) samples[phase].push_back({ui, scores[i]});
        if (scores[i] < scores[best]) best = i;
      }
    }
    if (best != 0) {  // move to the best perturbation
      const int k = (best - 1) / 2;
      u(k) += (best - 1) % 2 == 0 ? scale : -scale;
      x = poses[best];
      last_score = scores[best];
      continue;
    }
    if (phase == 0) {  // none improves: shrink to 10% and go on
      phase = 1;
      scale = th.fine_fraction;
      continue;
    }
    converged = true;  // the fine step finds none
    break;
  }
  r.final_score = last_score;
  r.correlation = normalised(th.fine_metric) ? correlation_of(last_score, n_pixels) : NAN;
  if (!converged) {
    return failure(std::move(r), UpdateStatus::kIterationCap,
                   "the thesis search did not settle within " + std::to_string(th.max_iterations) +
                       " iterations");
  }

  // R (figure 3.1): each degree of freedom's error curve, the scores recorded along that
  // Cholesky column through the final estimate, with every other coordinate equal. Scores of
  // a different metric (the coarse phase of the SSD-then-gradient option) are not comparable.
  std::vector<Sample> curve = samples[1];
  if (th.coarse_metric == th.fine_metric) {
    curve.insert(curve.end(), samples[0].begin(), samples[0].end());
  }
  Vec6 var_w = Vec6::Zero();
  const double sigma2 = last_score / n_pixels;  // per-pixel residual variance
  for (int k = 0; k < kDof; ++k) {
    std::vector<double> a, c;
    for (const Sample& s : curve) {
      Vec6 d = s.u - u;
      const double ak = d(k);
      d(k) = 0.0;
      if (d.cwiseAbs().maxCoeff() < 1e-9) {
        a.push_back(ak);
        c.push_back(s.score);
      }
    }
    if (th.r_fit == ThesisSearchConfig::RFit::kGaussian) {
      const NegatedGaussian g = fit_negated_gaussian(a, c, 0.0, 0.1 * th.fine_fraction, 50.0);
      var_w(k) = g.ok ? g.s * g.s : NAN;
    } else {
      const Parabola p = fit_parabola(a, c, 0.0);
      // c ~ c0 + k/2 a^2 with c = sum of squared residuals: the likelihood exp(-c / 2 sigma^2)
      // has variance 2 sigma^2 / k along the axis (times the residual correlation area).
      var_w(k) = p.ok && p.k > 0.0
                     ? 2.0 * sigma2 * correlation_area(ctx.cfg.metric.blur_sigma_px) / p.k
                     : NAN;
    }
  }
  // In the whitened coordinates the variances are independent (the thesis's diagonal R); in
  // the physical ones they come back through the Cholesky factor.
  const Mat6 R = ctx.L * var_w.asDiagonal() * ctx.L.transpose();
  return finish(std::move(r), x, R, ctx.pivot, ctx.cfg, ctx.t_s);
}

}  // namespace prenav::update::detail
