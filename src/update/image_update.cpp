#include <prenav/geo/units.hpp>
#include <prenav/io/config.hpp>
#include <prenav/update/curve_fit.hpp>
#include <prenav/update/image_update.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

using prenav::geo::kDegToRad;
using prenav::geo::kPi;

namespace prenav::update {

namespace {
constexpr int kDof = 6;
constexpr int kPatternTiles = 2 * kDof + 1;
// The chord method (GaussNewtonConfig::tracking_reuse_jacobian) keeps a Jacobian for steps up
// to this many difference steps.
constexpr double kChordMaxStep = 1.0;

using geo::Mat6;
using geo::RelativePose;
using geo::Vec6;

// The searches' coordinates: delta' = [ds'; dphi] with the rotation about a pivot of the lead
// (mid-fuselage by default) instead of the lead's origin at the nose tip. Rotating about the
// nose moves the whole airframe sideways, so a rotation and a translation look alike (a long
// valley); about the middle of the airframe they do not. The pivot p is fixed in the lead:
//   C' = exp(dphi x) C,  s' = s + ds' - (exp(dphi x) - I) C p.
// To first order delta = T delta' with T = [I (C p)x; 0 I] (geo::RelativePose coordinates).
struct Pivot {
  geo::Vec3 p_L = geo::Vec3::Zero();
  RelativePose plus(const RelativePose& x, const Vec6& d) const {
    const geo::Mat3 E = geo::exp_so3(d.tail<3>());
    return RelativePose{x.s_c + d.head<3>() - (E - geo::Mat3::Identity()) * x.C_L_c * p_L,
                        E * x.C_L_c};
  }
  Mat6 T(const RelativePose& x) const {
    Mat6 t = Mat6::Identity();
    t.block<3, 3>(0, 3) = geo::skew(x.C_L_c * p_L);
    return t;
  }
};

// Tile 0 is the nominal; tiles 1 + 2k and 2 + 2k are the nominal moved by +/- column k.
// With one_sided, tile 1 + k is the nominal moved by + column k (7 tiles).
std::vector<RelativePose> pattern(const Pivot& pivot, const RelativePose& x, const Mat6& columns,
                                  bool one_sided = false) {
  std::vector<RelativePose> poses;
  poses.reserve(kPatternTiles);
  poses.push_back(x);
  for (int k = 0; k < kDof; ++k) {
    poses.push_back(pivot.plus(x, columns.col(k)));
    if (!one_sided) poses.push_back(pivot.plus(x, -columns.col(k)));
  }
  return poses;
}

// The frame area-averaged to a level's tile size, then into the metric's feature space.
vision::FeatureImage reference_feature(const cv::Mat& frame_gray, cv::Size size,
                                       const vision::MetricConfig& metric) {
  if (frame_gray.size() == size) return vision::make_feature(frame_gray, metric);
  cv::Mat small;
  cv::resize(frame_gray, small, size, 0, 0, cv::INTER_AREA);
  return vision::make_feature(small, metric);
}

bool normalised(vision::Metric m) { return m != vision::Metric::kGradientThreshold; }

// For zero-mean unit-variance images a and b of n pixels, SSD = 2 n (1 - rho).
double correlation_of(double ssd, int n_pixels) { return 1.0 - ssd / (2.0 * n_pixels); }

// A white-noise residual blurred by a Gaussian of sigma_b pixels is correlated over an area
// of 4 pi sigma_b^2 pixels (the sum of its autocorrelation over all lags): the least-squares
// covariance sigma^2 (J^T J)^-1 must be inflated by it.
double correlation_area(double blur_sigma_px) {
  return std::max(1.0, 4.0 * kPi * blur_sigma_px * blur_sigma_px);
}

class Clock {
 public:
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

UpdateResult failure(UpdateResult r, UpdateStatus status, std::string reason) {
  r.status = status;
  r.reason = std::move(reason);
  return r;
}

// The status of an iteration whose nominal tile came back empty.
UpdateResult empty_nominal(UpdateResult r, const std::vector<double>& scores, bool first) {
  const bool all_empty =
      std::all_of(scores.begin(), scores.end(), [](double s) { return std::isinf(s); });
  if (first && all_empty) {
    return failure(std::move(r), UpdateStatus::kAllTilesEmpty,
                   "the tanker is outside every rendered tile at the predicted pose");
  }
  if (first) {
    return failure(std::move(r), UpdateStatus::kAllTilesEmpty,
                   "the tanker is outside the nominal tile at the predicted pose");
  }
  return failure(std::move(r), UpdateStatus::kLostTarget,
                 "the search moved the tanker out of the rendered view");
}

// Brings R from the pivot coordinates to geo::RelativePose's, adds the floor and checks it;
// the last step of every successful search.
UpdateResult finish(UpdateResult r, const RelativePose& pose, const Mat6& R_pivot,
                    const Pivot& pivot, const UpdateConfig& cfg, double t_s) {
  const Mat6 T = pivot.T(pose);
  Mat6 R = T * R_pivot * T.transpose();
  R = 0.5 * (R + R.transpose()).eval();
  R.diagonal() += cfg.r_floor_sigma.cwiseAbs2();
  R.block<3, 3>(0, 0) +=
      cfg.model_scale_sigma * cfg.model_scale_sigma * pose.s_c * pose.s_c.transpose();
  R.diagonal().tail<3>().array() += cfg.model_attitude_sigma * cfg.model_attitude_sigma;
  Eigen::LLT<Mat6> llt(R);
  if (!R.allFinite() || llt.info() != Eigen::Success) {
    return failure(std::move(r), UpdateStatus::kUnobservable,
                   "the final information matrix is singular: the frame does not constrain "
                   "every degree of freedom");
  }
  if (std::isfinite(r.correlation) && r.correlation < cfg.min_correlation) {
    std::string why = "the best render matches the frame with correlation " +
                      std::to_string(r.correlation) + " < min_correlation " +
                      std::to_string(cfg.min_correlation) + ": no tanker where predicted";
    return failure(std::move(r), UpdateStatus::kNoTarget, std::move(why));
  }
  r.status = UpdateStatus::kOk;
  r.measurement.t_s = t_s;
  r.measurement.pose = pose;
  r.measurement.R = R;
  return r;
}

}  // namespace

// ---- names ----------------------------------------------------------------------------

const char* search_name(SearchKind kind) { return io::name_of(kSearchNames, kind); }

std::vector<std::string> search_names() { return io::names_of(kSearchNames); }

SearchKind search_from_name(const std::string& name) {
  return io::parse_name(kSearchNames, name, "search");
}

const char* status_name(UpdateStatus status) { return io::name_of(kUpdateStatusNames, status); }

// ---- configuration ---------------------------------------------------------------------

namespace {
Vec6 read_pose_vector(const io::ConfigNode& node, const std::string& position_key,
                      const std::string& attitude_key, const Vec6& fallback) {
  Vec6 v = fallback;
  if (node.has(position_key)) v.head<3>() = node.get_vec3(position_key);
  if (node.has(attitude_key)) v.tail<3>() = node.get_vec3(attitude_key) * kDegToRad;
  for (int k = 0; k < kDof; ++k) {
    if (!(v(k) > 0.0) || !std::isfinite(v(k))) {
      node.fail(k < 3 ? position_key : attitude_key, "every component must be > 0");
    }
  }
  return v;
}
}  // namespace

UpdateConfig UpdateConfig::from_config(const io::ConfigNode& node) {
  UpdateConfig c;
  c.search = node.get_enum_or("search", kSearchNames, c.search);
  if (node.has("metric")) c.metric = vision::MetricConfig::from_config(node.child("metric"));
  c.rotation_pivot_L_m = node.get_vec3_or("rotation_pivot_L_m", c.rotation_pivot_L_m);
  c.min_frame_stddev = node.get_nonnegative_or("min_frame_stddev", c.min_frame_stddev);
  c.min_correlation = node.get_in_range_or("min_correlation", -1.0, 1.0, c.min_correlation);
  c.model_scale_sigma = node.get_in_range_or("model_scale_sigma", 0.0, 1.0, c.model_scale_sigma);
  if (node.has("model_attitude_sigma_deg"))
    c.model_attitude_sigma = node.get_in_range("model_attitude_sigma_deg", 0.0, 90.0) * kDegToRad;
  if (node.has("occlusion")) {
    c.occlusion = vision::OcclusionConfig::from_config(node.child("occlusion"));
  }
  if (node.has("r_floor")) {
    const io::ConfigNode f = node.child("r_floor");
    c.r_floor_sigma =
        read_pose_vector(f, "sigma_position_m", "sigma_attitude_deg", c.r_floor_sigma);
    f.finish();
  }
  if (node.has("thesis")) {
    const io::ConfigNode t = node.child("thesis");
    ThesisSearchConfig& th = c.thesis;
    th.coarse_metric = t.get_enum_or("coarse_metric", vision::kMetricNames, th.coarse_metric);
    th.fine_metric = t.get_enum_or("fine_metric", vision::kMetricNames, th.coarse_metric);
    th.fine_fraction = t.get_in_range_or("fine_fraction", 1e-3, 0.999, th.fine_fraction);
    th.max_iterations = t.get_int_in_range_or("max_iterations", 1, 1000000, th.max_iterations);
    th.r_fit = t.get_enum_or("r_fit", kRFitNames, th.r_fit);
    th.downscale = t.get_int_in_range_or("downscale", 1, 16, th.downscale);
    t.finish();
  }
  if (node.has("gauss_newton")) {
    const io::ConfigNode g = node.child("gauss_newton");
    GaussNewtonConfig& gn = c.gauss_newton;
    if (g.has("levels")) {
      const int levels = g.get_int_in_range("levels", 1, 5);
      gn.downscales.clear();
      for (int l = levels - 1; l >= 0; --l) gn.downscales.push_back(1 << l);
      gn.max_iterations.assign(levels, 6);
      gn.blur_sigma_px.assign(levels, 1.0);
    }
    if (g.has("blur_sigma_px")) {
      const Eigen::VectorXd b =
          g.get_vector("blur_sigma_px", static_cast<int>(gn.downscales.size()));
      for (int l = 0; l < b.size(); ++l) {
        if (!(b(l) >= 0.0)) g.fail("blur_sigma_px", "every blur must be >= 0");
        gn.blur_sigma_px[l] = b(l);
      }
    }
    gn.central_differences = g.get_bool_or("central_differences", gn.central_differences);
    gn.start_basin_fd_steps = g.get_nonnegative_or("start_basin_fd_steps", gn.start_basin_fd_steps);
    gn.tracking_reuse_jacobian =
        g.get_bool_or("tracking_reuse_jacobian", gn.tracking_reuse_jacobian);
    if (g.has("max_iterations")) {
      const Eigen::VectorXd it =
          g.get_vector("max_iterations", static_cast<int>(gn.downscales.size()));
      for (int l = 0; l < it.size(); ++l) {
        if (!(it(l) >= 1.0)) g.fail("max_iterations", "every level needs >= 1 iteration");
        if (it(l) != std::floor(it(l)) || it(l) > 1e6) {
          g.fail("max_iterations", "every level's count must be an integer <= 1000000");
        }
        gn.max_iterations[l] = static_cast<int>(it(l));
      }
    }
    gn.fd_step = read_pose_vector(g, "fd_step_position_m", "fd_step_attitude_deg", gn.fd_step);
    gn.lambda0 = g.get_positive_or("lambda0", gn.lambda0);
    gn.step_tolerance = g.get_positive_or("step_tolerance", gn.step_tolerance);
    gn.coarse_step_tolerance = g.get_positive_or("coarse_step_tolerance", gn.coarse_step_tolerance);
    gn.max_step_sigma = g.get_positive_or("max_step_sigma", gn.max_step_sigma);
    gn.min_residual_sigma = g.get_nonnegative_or("min_residual_sigma", gn.min_residual_sigma);
    gn.prealign_iterations =
        g.get_int_in_range_or("prealign_iterations", 0, 100, gn.prealign_iterations);
    gn.prealign_retry_correlation =
        g.get_in_range_or("prealign_retry_correlation", -1.0, 1.0, gn.prealign_retry_correlation);
    gn.prealign_min_sigma_m = g.get_nonnegative_or("prealign_min_sigma_m", gn.prealign_min_sigma_m);
    g.finish();
  }
  if (node.has("sigma_point")) {
    const io::ConfigNode s = node.child("sigma_point");
    SigmaPointConfig& sp = c.sigma_point;
    sp.kappa = s.get_in_range_or("kappa", -5.9, 100.0, sp.kappa);
    sp.max_iterations = s.get_int_in_range_or("max_iterations", 1, 1000000, sp.max_iterations);
    sp.min_shrink = s.get_in_range_or("min_shrink", 0.01, 1.0, sp.min_shrink);
    sp.step_tolerance = s.get_positive_or("step_tolerance", sp.step_tolerance);
    sp.fd_step = read_pose_vector(s, "fd_step_position_m", "fd_step_attitude_deg", sp.fd_step);
    sp.downscale = s.get_int_in_range_or("downscale", 1, 16, sp.downscale);
    s.finish();
  }
  node.finish();
  return c;
}

std::vector<int> UpdateConfig::required_downscales() const {
  switch (search) {
    case SearchKind::kThesis:
      return {thesis.downscale};
    case SearchKind::kGaussNewton:
      return gauss_newton.downscales;
    case SearchKind::kSigmaPoint:
      return {sigma_point.downscale};
  }
  return {};
}

// ---- the updater -----------------------------------------------------------------------

ImageUpdater::ImageUpdater(UpdateConfig config, std::vector<PoseRenderer*> renderers)
    : config_(std::move(config)), renderers_(std::move(renderers)) {
  if (config_.gauss_newton.max_iterations.size() != config_.gauss_newton.downscales.size() ||
      config_.gauss_newton.blur_sigma_px.size() != config_.gauss_newton.downscales.size()) {
    throw std::invalid_argument(
        "ImageUpdater: one max_iterations and one blur_sigma_px per Gauss-Newton level");
  }
  int finest = 1 << 30;
  for (PoseRenderer* r : renderers_) {
    if (r == nullptr) throw std::invalid_argument("ImageUpdater: null renderer");
    if (r->max_tiles() < kPatternTiles) {
      throw std::invalid_argument("ImageUpdater: a renderer holds fewer than 13 tiles");
    }
    if (r->downscale() < finest) {
      finest = r->downscale();
      frame_size_ = cv::Size(r->tile_size().width * finest, r->tile_size().height * finest);
    }
  }
  for (int d : config_.required_downscales()) level(d);  // throws when missing
}

PoseRenderer& ImageUpdater::level(int downscale) const {
  for (PoseRenderer* r : renderers_) {
    if (r->downscale() == downscale) return *r;
  }
  throw std::invalid_argument("ImageUpdater: no renderer with downscale " +
                              std::to_string(downscale));
}

namespace {

struct Context {
  const UpdateConfig& cfg;
  const RelativePose& prior;
  Pivot pivot;
  Mat6 P;  // the prior covariance in the pivot coordinates
  Mat6 L;  // lower Cholesky factor of P (3.22)
  const cv::Mat& frame_gray;
  double t_s;
};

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

// A feature image as a row of pixels (the feature images are continuous CV_32F).
Eigen::Map<const Eigen::RowVectorXf> pixels(const cv::Mat& m) {
  if (!m.isContinuous() || m.type() != CV_32F) {
    throw std::logic_error("gauss_newton: feature images must be continuous CV_32F");
  }
  return {m.ptr<float>(), static_cast<Eigen::Index>(m.total())};
}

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
  while (d(3) > 0.5 * kPi) d(3) -= kPi;
  while (d(3) <= -0.5 * kPi) d(3) += kPi;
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
                                  1.0 / std::pow(3.0 * kDegToRad, 2));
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

UpdateResult gauss_newton_search(const Context& ctx, const std::vector<PoseRenderer*>& levels,
                                 UpdateResult r) {
  const GaussNewtonConfig& gn = ctx.cfg.gauss_newton;
  const Vec6 max_step = gn.max_step_sigma * ctx.P.diagonal().cwiseSqrt();
  vision::MetricConfig metric = ctx.cfg.metric;
  RelativePose x = ctx.prior;
  if (gn.prealign_iterations > 0 &&
      ctx.P.diagonal().head<3>().maxCoeff() > gn.prealign_min_sigma_m * gn.prealign_min_sigma_m) {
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
  Eigen::Matrix<float, kDof, Eigen::Dynamic> J;  // rows: d(feature)/d(delta_k), per pixel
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
        // Residual and difference Jacobian, row by row (one-sided where a perturbed tile is
        // empty; a zero row when both are); J J^T and J r in one product each.
        for (int k = 0; k < kDof; ++k) {
          const vision::FeatureImage& fp = one_sided ? f[1 + k] : f[1 + 2 * k];
          const vision::FeatureImage& fm = one_sided ? f[0] : f[2 + 2 * k];
          const auto hk = static_cast<float>(h(k));
          if (one_sided) {
            if (fp.empty) {
              J.row(k).setZero();
            } else {
              J.row(k) = (pixels(fp.data) - f0) * (1.0f / hk);
            }
          } else if (!fp.empty && !fm.empty) {
            J.row(k) = (pixels(fp.data) - pixels(fm.data)) * (0.5f / hk);
          } else if (!fp.empty) {
            J.row(k) = (pixels(fp.data) - f0) * (1.0f / hk);
          } else if (!fm.empty) {
            J.row(k) = (f0 - pixels(fm.data)) * (1.0f / hk);
          } else {
            J.row(k).setZero();
          }
        }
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
  // R = k sigma_r^2 (J^T J)^-1, sigma_r^2 from the final residual, at least
  // min_residual_sigma^2, plus the floor (finish()).
  // Calibration (test/update/r_calibration_test.cpp, 30 tracking updates each at pre-contact
  // and contact, noise-free and with 2% sensor noise, error = measured pose boxminus the pose
  // the frame was rendered at): a noise-free synthetic match leaves a residual of ~0 while its
  // errors are rasterisation errors of 1.4-4.2 mm and 0.003-0.008 deg RMS per axis; the old R
  // (the residual alone plus a 5 mm / 1 cm / 0.01 deg floor) gave mean e^T R^-1 e of 1.87,
  // 0.66, 1.92, 0.78 (chi2(6): 6). With the residual sigma floored at 0.06 (normalised
  // intensity) and a floor of 1 mm / 2 mm / 0.002 deg: 8.20, 3.59, 8.79, 4.35, mean 6.23
  // (pre-contact errors are about twice contact's in these units; R follows J^T J only).
  const double sigma2 = std::max(c_final / std::max(1, n_final - kDof),
                                 gn.min_residual_sigma * gn.min_residual_sigma);
  Eigen::FullPivLU<Mat6> lu(A_final);
  if (!lu.isInvertible()) {
    return failure(std::move(r), UpdateStatus::kUnobservable,
                   "J^T J is singular at the final pose: the frame does not constrain every "
                   "degree of freedom");
  }
  const Mat6 R = correlation_area(gn.blur_sigma_px.back()) * sigma2 * lu.inverse();
  return finish(std::move(r), x, R, ctx.pivot, ctx.cfg, ctx.t_s);
}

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

// The occlusion check (vision/occlusion.hpp) of a successful search's pose, on the finest
// level the search used.
UpdateResult check_occlusion(const Context& ctx, PoseRenderer& renderer, double blur_sigma_px,
                             UpdateResult r) {
  const std::vector<cv::Mat> tiles = renderer.render({r.measurement.pose});
  ++r.render_calls;
  ++r.tiles_rendered;
  cv::Mat frame = ctx.frame_gray;
  if (frame.size() != renderer.tile_size()) {
    cv::resize(ctx.frame_gray, frame, renderer.tile_size(), 0, 0, cv::INTER_AREA);
  }
  const vision::UnexplainedRegion u = vision::unexplained_region(
      frame, tiles.front(), ctx.cfg.occlusion, blur_sigma_px, renderer.downscale());
  r.unexplained_fraction = u.fraction;
  if (vision::occluded(u, ctx.cfg.occlusion)) {
    return failure(std::move(r), UpdateStatus::kOccluded,
                   "the best render leaves " + std::to_string(u.area_px) + " px unexplained (" +
                       std::to_string(100.0 * u.fraction) +
                       "% of the tanker's silhouette > max_fraction " +
                       std::to_string(100.0 * ctx.cfg.occlusion.max_fraction) +
                       "%): an occluder or glare in the view");
  }
  return r;
}

}  // namespace

UpdateResult ImageUpdater::update(const geo::RelativePose& predicted, const geo::Mat6& covariance,
                                  const cv::Mat& frame, double t_s) {
  const Clock clock;
  UpdateResult r;
  r.measurement.t_s = t_s;
  auto done = [&](UpdateResult res) {
    res.latency_s = clock.seconds();
    return res;
  };
  if (frame.empty()) {
    return done(failure(std::move(r), UpdateStatus::kInvalidFrame, "the camera frame is empty"));
  }
  if (frame.size() != frame_size_) {
    return done(failure(std::move(r), UpdateStatus::kInvalidFrame,
                        "the camera frame is " + std::to_string(frame.cols) + "x" +
                            std::to_string(frame.rows) + ", the renderers expect " +
                            std::to_string(frame_size_.width) + "x" +
                            std::to_string(frame_size_.height)));
  }
  const Pivot pivot{config_.rotation_pivot_L_m};
  Mat6 T_inv = pivot.T(predicted);
  T_inv.block<3, 3>(0, 3) *= -1.0;
  Mat6 P = T_inv * covariance * T_inv.transpose();
  P = 0.5 * (P + P.transpose()).eval();
  Eigen::LLT<Mat6> llt(P);
  if (!covariance.allFinite() || llt.info() != Eigen::Success) {
    return done(failure(std::move(r), UpdateStatus::kCovarianceNotPd,
                        "the predicted relative-pose covariance is not positive definite "
                        "(no Cholesky factor, 3.22)"));
  }
  cv::Mat gray;
  try {
    gray = vision::to_gray_float(frame);
  } catch (const std::invalid_argument& e) {
    return done(failure(std::move(r), UpdateStatus::kInvalidFrame, e.what()));
  }
  cv::Scalar mean, stddev;
  cv::meanStdDev(gray, mean, stddev);
  if (!(stddev[0] >= config_.min_frame_stddev)) {
    return done(failure(std::move(r), UpdateStatus::kNoTarget,
                        "the camera frame is featureless (intensity std " +
                            std::to_string(stddev[0]) + " < min_frame_stddev " +
                            std::to_string(config_.min_frame_stddev) + "): no tanker in view"));
  }
  const Context ctx{config_, predicted, pivot, P, llt.matrixL(), gray, t_s};
  // Each search leaves its result, the finest renderer it used and that level's blur, for
  // the occlusion check below.
  UpdateResult res;
  PoseRenderer* finest = nullptr;
  double blur_sigma_px = config_.metric.blur_sigma_px;
  switch (config_.search) {
    case SearchKind::kThesis:
      finest = &level(config_.thesis.downscale);
      res = thesis_search(ctx, *finest, std::move(r));
      break;
    case SearchKind::kGaussNewton: {
      std::vector<PoseRenderer*> levels;
      for (int d : config_.gauss_newton.downscales) levels.push_back(&level(d));
      finest = levels.back();
      blur_sigma_px = config_.gauss_newton.blur_sigma_px.back();
      res = gauss_newton_search(ctx, levels, r);
      // Acquisition from a wide prior: when the search from the prediction fails (a false
      // basin: the iteration cap, a poor correlation, the tanker walked out of view), start
      // again from the prior's +/- 1 sigma points along its two widest principal axes (the
      // pre-alignment runs from each) and keep the best-correlated success.
      const GaussNewtonConfig& gn = config_.gauss_newton;
      const bool wide =
          gn.prealign_iterations > 0 &&
          P.diagonal().head<3>().maxCoeff() > gn.prealign_min_sigma_m * gn.prealign_min_sigma_m;
      // (All tiles empty: at the prediction, or where the search went; a start elsewhere in
      // the prior may see the tanker.)
      if (wide && (!res.ok() || res.correlation < gn.prealign_retry_correlation)) {
        Eigen::SelfAdjointEigenSolver<Mat6> eig(P);
        UpdateResult best = res;
        auto good = [&](const UpdateResult& u) {
          return u.ok() && u.correlation >= gn.prealign_retry_correlation;
        };
        for (int axis = kDof - 1; axis >= kDof - 2 && !good(best); --axis) {
          for (double sign : {1.0, -1.0}) {
            const Vec6 d = sign * std::sqrt(std::max(0.0, eig.eigenvalues()(axis))) *
                           eig.eigenvectors().col(axis);
            const RelativePose start = pivot.plus(predicted, d);
            const Context c2{config_, start, pivot, P, llt.matrixL(), gray, t_s};
            UpdateResult r2 = gauss_newton_search(c2, levels, UpdateResult{});
            best.render_calls += r2.render_calls;
            best.tiles_rendered += r2.tiles_rendered;
            best.iterations += r2.iterations;
            if (r2.ok() && (!best.ok() || r2.correlation > best.correlation)) {
              r2.render_calls = best.render_calls;
              r2.tiles_rendered = best.tiles_rendered;
              r2.iterations = best.iterations;
              best = std::move(r2);
            }
          }
        }
        res = std::move(best);
      }
      break;
    }
    case SearchKind::kSigmaPoint:
      finest = &level(config_.sigma_point.downscale);
      res = sigma_point_search(ctx, *finest, std::move(r));
      break;
  }
  if (res.ok() && config_.occlusion.enabled && finest != nullptr) {
    res = check_occlusion(ctx, *finest, blur_sigma_px, std::move(res));
  }
  return done(std::move(res));
}

}  // namespace prenav::update
