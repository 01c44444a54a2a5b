#include <prenav/geo/units.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "search.hpp"
#include <algorithm>
#include <cmath>

namespace prenav::update::detail {

// ---- acquisition: silhouette moments (GaussNewtonConfig::prealign_*) ---------------------

// [centroid u, centroid v (px), log spread, principal-axis angle (rad)] of the blurred
// gradient magnitude: the outline and the inner edges of the tanker, independent of its
// brightness against the sky. Where the tanker is clipped by the image border the frame and
// a render at the same pose are clipped alike, so the fixed point is still the true pose.
using Moments4 = Eigen::Matrix<double, 4, 1>;
bool silhouette_moments(const cv::Mat& image, Moments4* m) {
  cv::Mat g = vision::to_gray_float(image), gx, gy, mag;
  cv::GaussianBlur(g, g, cv::Size(), 1.0, 1.0);
  cv::Sobel(g, gx, CV_32F, 1, 0, 3);
  cv::Sobel(g, gy, CV_32F, 0, 1, 3);
  cv::magnitude(gx, gy, mag);
  const cv::Moments mo = cv::moments(mag, false);
  if (!(mo.m00 > 1e-6)) return false;
  const double mu20 = mo.mu20 / mo.m00, mu02 = mo.mu02 / mo.m00, mu11 = mo.mu11 / mo.m00;
  const double spread2 = mu20 + mu02;
  if (!(spread2 > 1e-6)) return false;
  (*m) << mo.m10 / mo.m00, mo.m01 / mo.m00, 0.5 * std::log(spread2),
      0.5 * std::atan2(2.0 * mu11, mu20 - mu02);
  return true;
}

// a - b with the angle wrapped to (-pi/2, pi/2] (an axis, not a direction).
Moments4 moment_difference(const Moments4& a, const Moments4& b) {
  Moments4 d = a - b;
  while (d(3) > 0.5 * geo::kPi) d(3) -= geo::kPi;
  while (d(3) <= -0.5 * geo::kPi) d(3) += geo::kPi;
  return d;
}

// Regularised Gauss-Newton on the moments: minimise |z - m(x)|^2_S + |x - x0|^2_P over the
// pivot coordinates, the Jacobian by central differences of a quarter prior sigma (moments are
// smooth over far more than that). Returns the pre-aligned pose (the prediction when the
// moments are unusable: the levels then report why).
RelativePose moment_prealign(const Context& ctx, PoseRenderer& renderer, UpdateResult* r) {
  const GaussNewtonConfig& gn = ctx.cfg.gauss_newton;
  RelativePose x = ctx.prior;
  cv::Mat small;
  cv::resize(ctx.frame_gray, small, renderer.tile_size(), 0, 0, cv::INTER_AREA);
  Moments4 z;
  if (!silhouette_moments(small, &z)) return x;
  // Feature noise: what the coarse renderer's rasterisation resolves (0.3 px, 1% of the
  // spread); small against the prior, so the step follows the image. The principal axis of
  // the nearly round edge distribution seen from behind is poorly defined (a 4 deg roll turns
  // it by ~20 deg): 3 deg keeps it from dominating.
  const Moments4 s_inv = Moments4(1.0 / (0.3 * 0.3), 1.0 / (0.3 * 0.3), 1.0 / (0.01 * 0.01),
                                  1.0 / std::pow(3.0 * geo::kDegToRad, 2));
  const Mat6 P_inv = ctx.P.inverse();
  const Vec6 h = 0.25 * ctx.P.diagonal().cwiseSqrt();
  Vec6 D = Vec6::Zero();  // accumulated step from the prediction
  // A wide prior may predict the tanker wholly outside the view (faults_initial_error.yaml,
  // 10 m and 5 deg per axis, did in 14 of 30 runs): no moments to compare, no Jacobian. Turn the
  // prediction about the camera centre until its pivot (mid-airframe) lies on the ray
  // through the frame's silhouette centroid, range and attitude kept; the regularisation
  // below counts that move as part of the step from the prediction.
  {
    const render::CameraIntrinsics cam = renderer.tile_camera();
    const geo::Vec3 q = x.s_c + x.C_L_c * ctx.pivot.p_L;
    const bool in_view = q.z() > 0.0 && [&] {
      const Eigen::Vector2d uv = cam.project(q);
      return uv.x() >= 0.0 && uv.x() <= cam.width - 1.0 && uv.y() >= 0.0 &&
             uv.y() <= cam.height - 1.0;
    }();
    Moments4 m_pred;
    const bool visible = in_view && [&] {
      const std::vector<cv::Mat> tile = renderer.render({x});
      ++r->render_calls;
      ++r->tiles_rendered;
      return silhouette_moments(tile.front(), &m_pred);
    }();
    if (!visible) {
      const geo::Vec3 ray((z(0) - cam.cx) / cam.fx, (z(1) - cam.cy) / cam.fy, 1.0);
      const geo::Vec3 q_new = q.norm() * ray.normalized();
      D.head<3>() = q_new - q;
      x = ctx.pivot.plus(x, D);
    }
  }
  RelativePose x_prev = x;
  for (int it = 0; it < gn.prealign_iterations; ++it) {
    const std::vector<RelativePose> poses = pattern(ctx.pivot, x, h.asDiagonal());
    const std::vector<cv::Mat> tiles = renderer.render(poses);
    ++r->render_calls;
    r->tiles_rendered += static_cast<int>(poses.size());
    Moments4 m0;
    if (!silhouette_moments(tiles[0], &m0)) {  // the last step lost the tanker: undo it
      x = x_prev;
      break;
    }
    Eigen::Matrix<double, 4, kDof> J = Eigen::Matrix<double, 4, kDof>::Zero();
    for (int k = 0; k < kDof; ++k) {
      Moments4 mp, mm;
      if (silhouette_moments(tiles[1 + 2 * k], &mp) && silhouette_moments(tiles[2 + 2 * k], &mm)) {
        J.col(k) = moment_difference(mp, mm) / (2.0 * h(k));
      }
    }
    const Moments4 e = moment_difference(z, m0);
    const Mat6 A = J.transpose() * s_inv.asDiagonal() * J + P_inv;
    const Vec6 b = J.transpose() * s_inv.asDiagonal() * e - P_inv * D;
    Vec6 step = A.ldlt().solve(b);
    if (!step.allFinite()) break;
    const Vec6 max_step = gn.max_step_sigma * ctx.P.diagonal().cwiseSqrt();
    step = step.cwiseMax(-max_step).cwiseMin(max_step);
    x_prev = x;
    x = ctx.pivot.plus(x, step);
    D += step;
    // Within a coarse pixel: the levels take it from here.
    if (e.head<2>().norm() < 0.5 && (step.array().abs() < h.array()).all()) break;
  }
  return x;
}

bool wide_prior(const GaussNewtonConfig& gn, const Mat6& P_pivot) {
  return gn.prealign_iterations > 0 && P_pivot.diagonal().head<3>().maxCoeff() >
                                           gn.prealign_min_sigma_m * gn.prealign_min_sigma_m;
}

UpdateResult gauss_newton_acquire(const Context& ctx, const std::vector<PoseRenderer*>& levels,
                                  UpdateResult r, LevelSearch search) {
  UpdateResult res = search(ctx, levels, std::move(r));
  // Acquisition from a wide prior: when the search from the prediction fails (a false basin:
  // the iteration cap, a poor correlation, the tanker walked out of view), start again from
  // the prior's +/- 1 sigma points along its two widest principal axes (the pre-alignment runs
  // from each) and keep the best-correlated success. (All tiles empty: at the prediction, or
  // where the search went; a start elsewhere in the prior may see the tanker.)
  const GaussNewtonConfig& gn = ctx.cfg.gauss_newton;
  if (!wide_prior(gn, ctx.P) || (res.ok() && res.correlation >= gn.prealign_retry_correlation)) {
    return res;
  }
  const Eigen::SelfAdjointEigenSolver<Mat6> eig(ctx.P);
  UpdateResult best = res;
  auto good = [&](const UpdateResult& u) {
    return u.ok() && u.correlation >= gn.prealign_retry_correlation;
  };
  const auto search_from = [&](const RelativePose& start) {
    const Context c2{ctx.cfg, start,          ctx.pivot, ctx.P,
                     ctx.L,   ctx.frame_gray, ctx.t_s,   ctx.direct_maps};
    UpdateResult r2 = search(c2, levels, UpdateResult{});
    best.render_calls += r2.render_calls;
    best.tiles_rendered += r2.tiles_rendered;
    best.iterations += r2.iterations;
    if (r2.ok() && (!best.ok() || r2.correlation > best.correlation)) {
      r2.render_calls = best.render_calls;
      r2.tiles_rendered = best.tiles_rendered;
      r2.iterations = best.iterations;
      best = std::move(r2);
    }
  };
  // A search that ended on a pose the occlusion check refused (more of the silhouette
  // unexplained than an occluder-free frame leaves) converged somewhere, from a prior metres
  // wide often short of the truth: first the pyramid once more from there, as the next frame
  // would start (6 of the main job's 30 first frames ended so).
  if (res.status == UpdateStatus::kOccluded) search_from(res.measurement.pose);
  for (int axis = kDof - 1; axis >= kDof - 2 && !good(best); --axis) {
    for (double sign : {1.0, -1.0}) {
      const Vec6 d =
          sign * std::sqrt(std::max(0.0, eig.eigenvalues()(axis))) * eig.eigenvectors().col(axis);
      search_from(ctx.pivot.plus(ctx.prior, d));
    }
  }
  // Attitude hypotheses: the widest axis of the prior's attitude block (the lead's heading:
  // 5 deg in P0, turned into metres of position by the lead model by the first frame) at
  // +/- 1, 2 and 3 sigma, the position the prior's; the pre-alignment of each start moves the
  // position onto the frame's silhouette. On the main job (30 runs, seed 1) they took the
  // first frames accepted from 22 to 25 of 30: the searches they replace ended in false
  // basins (tens of degrees of roll, metres of range) that the occlusion check refused.
  if (!good(best)) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> att(ctx.P.bottomRightCorner<3, 3>());
    const geo::Vec3 axis = att.eigenvectors().col(2);
    const double sigma = std::sqrt(std::max(0.0, att.eigenvalues()(2)));
    for (double k : {1.0, -1.0, 2.0, -2.0, 3.0, -3.0}) {
      if (good(best)) break;
      Vec6 d = Vec6::Zero();
      d.tail<3>() = k * sigma * axis;
      search_from(ctx.pivot.plus(ctx.prior, d));
    }
  }
  return best;
}

}  // namespace prenav::update::detail
