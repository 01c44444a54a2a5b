// The direct search (UpdateConfig::search = direct; issue 12): Gauss-Newton on the raw
// intensities of the frame against a photometric model of one render per iteration.
//
// (The linearisation at one pose - the photometric model, its robust weights and the pose
// Jacobian - is direct_linearisation.cpp's; the compared region direct_roi.cpp's.)
//
// R = k sigma_r^2 (J^T W J - J^T W P (P^T W P)^-1 P^T W J)^-1: the weighted residual and the
// photometric parameters P marginalised (the Schur complement), k the blur's correlation
// area. B, the sensitivity to the filter's consider parameters: the same least-squares
// solve applied to the image displacement each calibration error causes (focal length:
// (u - c) e; principal point: a shift; distortion: e (D(u) - u)), and in closed form for a
// camera rotation, the model's scale and the shape's pose bias.
#include <prenav/geo/units.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "direct_search_parts.hpp"
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace prenav::update::detail {

namespace {

// A rejected step shorter than this many difference steps is the rasterisation's floor.
constexpr double kFloorSteps = 0.5;

// The pose change (pivot coordinates) whose model change J delta best matches y (levels per
// pixel): the marginalised least-squares solve.
Vec6 solve_displacement(const Linearisation& L, const Eigen::LDLT<Mat6>& A, const VecXf& y) {
  const VecXf Wy = L.w.cwiseProduct(y);
  const VecX bJ = (L.M.leftCols<kDof>().transpose() * Wy).cast<double>();
  const VecX bP = (L.M.rightCols(L.p).transpose() * Wy).cast<double>();
  const Vec6 b = bJ - L.CinvBt.transpose() * bP;
  return A.solve(b);
}

// The measurement's sensitivities to the consider parameters (geo::cx), in RelativePose
// coordinates: z = h(x) + B c.
geo::Mat6xC consider_sensitivity(const Context& ctx, const Linearisation& L, const Roi& roi,
                                 PoseRenderer& renderer, std::size_t level_index,
                                 const RelativePose& pose) {
  geo::Mat6xC B = geo::Mat6xC::Zero();
  const Mat6 T = ctx.pivot.T(pose);
  const Eigen::LDLT<Mat6> A(L.A);
  const render::CameraIntrinsics cam = renderer.tile_camera();
  const int n = static_cast<int>(L.f.size());
  const auto ds = static_cast<float>(renderer.downscale());
  VecXf yf(n), yx(n), yy(n), yd(n);
  const cv::Mat* dist = nullptr;
  if (ctx.direct_maps != nullptr && level_index < ctx.direct_maps->distortion_px.size() &&
      !ctx.direct_maps->distortion_px[level_index].empty()) {
    dist = &ctx.direct_maps->distortion_px[level_index];
  }
  for (int k = 0; k < n; ++k) {
    const int u = roi.rect.x + roi.xs[static_cast<std::size_t>(k)];
    const int v = roi.rect.y + roi.ys[static_cast<std::size_t>(k)];
    // A frame displaced by d reads f(u) = m(u - d) = m - grad m . d; the fit follows with
    // J delta = -grad m . d, and that delta is the measurement's error.
    yf(k) = -(L.gx(k) * static_cast<float>(u - cam.cx) + L.gy(k) * static_cast<float>(v - cam.cy));
    yx(k) = -L.gx(k) / ds;  // per full-resolution pixel of principal point
    yy(k) = -L.gy(k) / ds;
    if (dist != nullptr) {
      const cv::Vec2f d = dist->at<cv::Vec2f>(v, u);
      yd(k) = -(L.gx(k) * d[0] + L.gy(k) * d[1]);  // per unit fraction of the distortion
    } else {
      yd(k) = 0.0f;
    }
  }
  B.col(geo::cx::kFocal) = T * solve_displacement(L, A, yf);
  B.col(geo::cx::kPrincipalPoint) = T * solve_displacement(L, A, yx);
  B.col(geo::cx::kPrincipalPoint + 1) = T * solve_displacement(L, A, yy);
  B.col(geo::cx::kDistortion) = T * solve_displacement(L, A, yd);
  // The true camera axes turned by b (C_c_true = exp(-b x) C_c): the image shows the pose
  // turned by -b, s -> s + s x b, C_L_c -> exp(-b x) C_L_c.
  B.block<3, 3>(0, geo::cx::kBoresight) = geo::skew(pose.s_c);
  B.block<3, 3>(3, geo::cx::kBoresight) = -geo::Mat3::Identity();
  // A tanker (1 + e) times its model about the model's origin renders like the model at
  // s_c / (1 + e): the fit lands e s_c short.
  B.block<3, 1>(0, geo::cx::kModelScale) = -pose.s_c;
  B.block<6, 6>(0, geo::cx::kPoseBias) = Mat6::Identity();
  return B;
}

// The standard deviation per axis (pivot coordinates) of the image part of the R a search
// ending at linearisation L would report (direct_search's end, before finish() adds the
// floors and the model terms): what a step is compared with to be taken unconfirmed.
Vec6 image_sigma(const Linearisation& L, const GaussNewtonConfig& gn, const DirectConfig& dc) {
  const double dof = std::max(1.0, L.wsum - kDof - L.p);
  const double sigma_r = std::max(std::sqrt(L.wrr / dof), dc.min_residual_sigma);
  const Mat6 Ainv = L.A.inverse();
  return (correlation_area(gn.blur_sigma_px.back()) * sigma_r * sigma_r * Ainv.diagonal())
      .cwiseMax(0.0)
      .cwiseSqrt();
}

// The occlusion check on the fitted model: pixels inside the silhouette (one pixel in from
// its edge) that the fit leaves more than residual_level off, opened by min_width_px.
// Outside the silhouette lies the sky, whose clouds the fit does not model and the pose does
// not depend on; inside, a per-group photometric fit explains any temperature mismatch of
// a whole class of parts, so what is left is an occluder (or a different airframe).
void occlusion_of(const Linearisation& L, const Roi& roi, const cv::Mat& frame_blur, int downscale,
                  const vision::OcclusionConfig& oc, UpdateResult* r) {
  cv::Mat res;
  cv::absdiff(L.model, frame_blur(roi.rect), res);
  cv::Mat inside;
  cv::erode(L.coverage, inside, cv::Mat());
  cv::Mat out = (res > oc.residual_level) & inside;
  const int wpx = std::max(1, (oc.min_width_px + downscale - 1) / downscale);
  if (wpx > 1) {
    cv::morphologyEx(out, out, cv::MORPH_OPEN,
                     cv::getStructuringElement(cv::MORPH_RECT, cv::Size(wpx, wpx)));
  }
  const int area = cv::countNonZero(out);
  r->unexplained_fraction = L.silhouette_px > 0 ? static_cast<double>(area) / L.silhouette_px
                                                : std::numeric_limits<double>::infinity();
}

// The normalised correlation of the fitted model and the frame over the rect.
double correlation(const cv::Mat& model, const cv::Mat& frame) {
  cv::Mat a, b;
  model.convertTo(a, CV_64F);
  frame.convertTo(b, CV_64F);
  cv::Scalar ma, sa, mb, sb;
  cv::meanStdDev(a, ma, sa);
  cv::meanStdDev(b, mb, sb);
  if (!(sa[0] > 0.0) || !(sb[0] > 0.0)) return 0.0;
  return cv::mean((a - ma[0]).mul(b - mb[0]))[0] / (sa[0] * sb[0]);
}

}  // namespace

UpdateResult direct_search(const Context& ctx, const std::vector<PoseRenderer*>& levels,
                           UpdateResult r) {
  const GaussNewtonConfig& gn = ctx.cfg.gauss_newton;
  const DirectConfig& dc = ctx.cfg.direct;
  for (PoseRenderer* lv : levels) {
    if (!lv->has_geometry()) {
      throw std::logic_error("direct search: the renderers need geometry outputs");
    }
  }
  const Vec6 max_step = gn.max_step_sigma * ctx.P.diagonal().cwiseSqrt();
  RelativePose x = ctx.prior;
  if (wide_prior(gn, ctx.P)) x = moment_prealign(ctx, *levels.front(), &r);
  const std::size_t start = gauss_newton_start_level(gn, ctx.P, levels);
  Linearisation final_lin;
  Roi final_roi;
  cv::Mat final_frame;
  std::size_t final_level = 0;
  bool first = true;
  for (std::size_t li = start; li < levels.size(); ++li) {
    PoseRenderer& renderer = *levels[li];
    const cv::Size size = renderer.tile_size();
    const double sigma = gn.blur_sigma_px[li];
    const bool last_level = li + 1 == levels.size();
    const Loss loss =
        last_level ? dc.loss : (dc.loss == Loss::kLeastSquares ? dc.loss : Loss::kHuber);
    cv::Mat frame;
    if (ctx.frame_gray.size() == size) {
      frame = ctx.frame_gray.clone();
    } else {
      cv::resize(ctx.frame_gray, frame, size, 0, 0, cv::INTER_AREA);
    }
    if (sigma > 0.0) cv::GaussianBlur(frame, frame, cv::Size(), sigma, sigma, cv::BORDER_REPLICATE);
    const Vec6 h = gn.fd_step * static_cast<double>(renderer.downscale());
    const int reach = static_cast<int>(std::ceil(3.0 * (sigma + 1.0))) + 1;
    const int margin = (dc.roi_margin_px + renderer.downscale() - 1) / renderer.downscale();

    double lambda = gn.lambda0;
    double scale = 0.0;  // fixed at the level's first linearisation
    Roi roi;
    bool have_roi = false;
    Linearisation acc;  // the last accepted point's
    bool have_acc = false;
    RelativePose x_acc = x;
    bool converged = false;
    double last_step_in_h = 1e9;
    double moved_px = 0.0;  // the model's image motion since the ROI was made
    int accepted = 0;       // steps accepted on this level
    Roi prev_roi;           // the ROI before a rebuild and its last weights, carried over
    VecXf prev_w, carried_w;
    bool have_prev = false;
    for (int it = 0; it < gn.max_iterations[li] * 2; ++it) {
      const GeometryTile gt = renderer.render_geometry(x);
      r.render_s += gt.draw_s;
      r.readback_s += gt.readback_s;
      ++r.render_calls;
      ++r.tiles_rendered;
      ++r.iterations;
      const Coverage coverage = coverage_of(gt.surface);
      if (coverage.count == 0) {
        return empty_nominal(std::move(r), std::vector<double>(1, INFINITY), first);
      }
      if (!have_roi) {
        roi = make_roi(gt.image, coverage, margin, reach, sigma);
        have_roi = true;
        if (have_prev) carried_w = carry_weights(prev_roi, prev_w, roi, coverage.tile);
      }
      Linearisation L;
      const Clock score_clock;
      linearise(ctx, renderer, x, gt, coverage, frame, roi, sigma, loss, scale,
                have_acc ? &acc.w : (have_prev ? &carried_w : nullptr), &L);
      have_prev = false;
      r.score_s += score_clock.seconds();
      first = false;
      if (scale == 0.0) scale = L.scale;
      if (L.touches) {
        // The pose moved the model to the ROI's edge: a new ROI (and cost) from here.
        have_roi = false;
        have_acc = false;
        scale = 0.0;
        moved_px = 0.0;
        x_acc = x;
        continue;
      }
      if (have_acc && L.cost > acc.cost) {
        lambda *= 10.0;
        // No descent left, a coarse level at its resolution's floor, or a rejected step
        // shorter than half a difference step (the rasterisation's noise floor): the
        // minimum is here.
        if (lambda > 1e6 || !last_level || last_step_in_h < kFloorSteps) {
          x = x_acc;
          converged = true;
          break;
        }
        Mat6 Mm = acc.A;
        Mm.diagonal() += lambda * acc.A.diagonal();
        Vec6 retry = Mm.ldlt().solve(-acc.g);
        if (!retry.allFinite()) retry.setZero();
        retry = retry.cwiseMax(-max_step).cwiseMin(max_step);
        x = ctx.pivot.plus(x_acc, retry);
        last_step_in_h = (retry.cwiseAbs().array() / h.array()).maxCoeff();
        if ((retry.cwiseAbs().array() < gn.step_tolerance * h.array()).all()) {
          x = x_acc;
          converged = true;
          break;
        }
        continue;
      }
      x_acc = x;
      acc = std::move(L);
      have_acc = true;
      lambda = std::max(lambda * 0.1, 1e-7);
      // The scale follows the residuals down as the fit converges (the next trial is
      // compared at the same scale).
      if (loss != Loss::kLeastSquares) {
        scale = scale_of(acc, dc);
        acc.scale = scale;
        acc.cost = cost_of(acc, loss, scale, dc);
      }
      Mat6 Mm = acc.A;
      Mm.diagonal() += lambda * acc.A.diagonal();
      Vec6 step = Mm.ldlt().solve(-acc.g);
      if (!step.allFinite()) step.setZero();
      step = step.cwiseMax(-max_step).cwiseMin(max_step);
      last_step_in_h = (step.cwiseAbs().array() / h.array()).maxCoeff();
      const double tol = last_level ? gn.step_tolerance : gn.coarse_step_tolerance;
      if ((step.cwiseAbs().array() < tol * h.array()).all()) {
        converged = true;  // the step is below the tolerance: x_acc is the minimum
        break;
      }
      x = ctx.pivot.plus(x_acc, step);
      ++accepted;
      if (last_level && accepted >= 2 && dc.final_step_sigma > 0.0 &&
          (step.cwiseAbs().array() < dc.final_step_sigma * image_sigma(acc, gn, dc).array())
              .all()) {
        // Short enough to take unconfirmed (DirectConfig::final_step_sigma).
        x_acc = x;
        converged = true;
        break;
      }
      // Past the band's slack the edges may leave it: a new ROI at the next render.
      moved_px += image_motion(renderer.tile_camera(), acc.box_L, x_acc, x);
      if (moved_px > kSlackPx) {
        prev_roi = roi;
        prev_w = acc.w;
        have_prev = true;
        have_roi = false;
        have_acc = false;
        moved_px = 0.0;
      }
    }
    x = x_acc;
    // A coarse level whose steps each moved the model past the ROI's slack (acquisition from a
    // wide prior: every iteration a new ROI, so no cost to compare) still ends at its last
    // accepted point: the next, finer level takes it from there. The finest level must end on
    // an accepted linearisation (its cost and weights are the measurement's).
    if (!have_acc && (last_level || accepted == 0)) {
      return failure(std::move(r), UpdateStatus::kLostTarget,
                     "the direct search kept moving the tanker out of its region of interest");
    }
    if (!converged && last_level) {
      r.final_score = acc.cost;
      return failure(std::move(r), UpdateStatus::kIterationCap,
                     "the direct search did not converge within " +
                         std::to_string(2 * gn.max_iterations[li]) +
                         " iterations at full resolution");
    }
    final_lin = std::move(acc);
    final_roi = roi;
    final_level = li;
    final_frame = frame;
  }
  Linearisation& L = final_lin;
  if (dc.part_separation) {
    // Fault detection and exclusion over the airframe's parts (direct_parts.cpp), with R's
    // scale: k sigma_r^2 as below.
    const double dof0 = std::max(1.0, L.wsum - kDof - L.p);
    const double sr0 = std::max(std::sqrt(L.wrr / dof0), dc.min_residual_sigma);
    const PartSeparation ps =
        separate_parts(&L, correlation_area(gn.blur_sigma_px.back()) * sr0 * sr0, dc);
    r.parts_tested = ps.tested;
    r.part_statistic = ps.tested > 0 ? ps.statistic : std::numeric_limits<double>::quiet_NaN();
    // In the search again after an exclusion, any part that disagrees fails the update.
    if (ps.disagree || (dc.exclude_part > 0 && ps.excluded >= 0)) {
      std::string why = "the airframe's parts disagree: the fit without part " +
                        std::to_string(ps.worst) + " separates by chi2 " +
                        std::to_string(ps.statistic) + " (> the chi2(6) quantile of " +
                        "part_false_alarm), and the others still disagree without it";
      return failure(std::move(r), UpdateStatus::kPartsDisagree, std::move(why));
    }
    if (ps.excluded >= 0) {
      // The measurement is the fit without it, searched again from the sub-fit's pose (one
      // Gauss-Newton step from the full fit's) with its pixels left out; there the other
      // parts are tested again, and one that still disagrees fails the update.
      Vec6 step = L.A.ldlt().solve(-L.g);
      if (!step.allFinite()) step.setZero();
      const RelativePose start = ctx.pivot.plus(x, step);
      UpdateConfig cfg = ctx.cfg;
      cfg.direct.exclude_part = ps.excluded + 1;
      const Context again{cfg,   start,          ctx.pivot, ctx.P,
                          ctx.L, ctx.frame_gray, ctx.t_s,   ctx.direct_maps};
      UpdateResult r2 = direct_search(again, levels, std::move(r));  // its timings add up
      r2.excluded_part = ps.excluded;
      r2.parts_tested = std::max(r2.parts_tested, ps.tested);
      r2.part_statistic = ps.statistic;
      return r2;
    }
  }
  r.final_score = L.cost;
  if (L.bend) r.wing_bend_m = L.theta(L.p - 1);
  r.correlation = correlation(L.model, final_frame(final_roi.rect));
  double inl = 0.0, all = 0.0;
  r.downweighted = cv::Mat::zeros(levels[final_level]->tile_size(), CV_8U);
  for (Eigen::Index i = 0; i < L.r.size(); ++i) {
    all += final_roi.mult(i);
    if (L.w(i) > 0.5f * final_roi.mult(i)) {
      inl += final_roi.mult(i);
    } else if (L.valid(i) > 0.0f) {
      // A grid pixel stands for the kGrid x kGrid block about it.
      const auto u = static_cast<std::size_t>(i);
      const int half = final_roi.mult(i) > 1.0f ? kGrid / 2 : 0;
      const cv::Rect cell(final_roi.rect.x + final_roi.xs[u] - half,
                          final_roi.rect.y + final_roi.ys[u] - half, 2 * half + 1, 2 * half + 1);
      r.downweighted(cell & cv::Rect(cv::Point(), r.downweighted.size())).setTo(255);
    }
  }
  const double dof = std::max(1.0, L.wsum - kDof - L.p);
  r.residual_sigma = std::sqrt(L.wrr / dof);
  r.inlier_fraction = inl / std::max(1.0, all);
  const double sigma_r = std::max(r.residual_sigma, dc.min_residual_sigma);
  Eigen::FullPivLU<Mat6> lu(L.A);
  if (!lu.isInvertible()) {
    return failure(std::move(r), UpdateStatus::kUnobservable,
                   "J^T W J is singular at the final pose: the frame does not constrain every "
                   "degree of freedom");
  }
  const Mat6 R = correlation_area(gn.blur_sigma_px.back()) * sigma_r * sigma_r * lu.inverse();
  PoseRenderer& finest = *levels[final_level];
  occlusion_of(L, final_roi, final_frame, finest.downscale(), ctx.cfg.occlusion, &r);
  r = finish(std::move(r), x, R, ctx.pivot, ctx.cfg, ctx.t_s);
  if (!r.ok()) return r;
  if (vision::occluded_fraction(r.unexplained_fraction, ctx.cfg.occlusion)) {
    // The reason first: the order in which a call's arguments are evaluated is unspecified.
    std::string why = "the fitted model leaves " + std::to_string(100.0 * r.unexplained_fraction) +
                      "% of the tanker's silhouette unexplained (> max_fraction " +
                      std::to_string(100.0 * ctx.cfg.occlusion.max_fraction) +
                      "%): an occluder, glare, or not this airframe";
    return failure(std::move(r), UpdateStatus::kOccluded, std::move(why));
  }
  if (dc.consider) {
    r.measurement.B = consider_sensitivity(ctx, L, final_roi, finest, final_level, x);
  }
  return r;
}

}  // namespace prenav::update::detail
