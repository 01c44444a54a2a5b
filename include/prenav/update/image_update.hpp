#pragma once
// The image update (thesis section 3.2.2): from the EKF's predicted relative pose, its 6x6
// covariance H P H^T and a camera frame, find the relative pose whose rendering best matches
// the frame, and its measurement covariance R.
//
// Three searches, all in the perturbation coordinates of geo::RelativePose
// (delta = [ds_c (m); dphi_c (rad)]):
//   thesis        the thesis's pattern search, faithfully: perturbations +/- the columns of the
//                 Cholesky factor of the covariance (3.22)-(3.23), nominal and all 12
//                 perturbations in one atlas per iteration, move to the best, shrink to 10%
//                 when none improves, stop when the fine step finds none; R from a negated
//                 Gaussian (or parabola) fitted to each degree of freedom's recorded error
//                 curve (figure 3.1). Optionally coarse SSD then fine gradient (4.1.4).
//   gauss_newton  ours: Levenberg-Marquardt on the per-pixel residuals of the feature images,
//                 the Jacobian by central differences from the same 13-tile atlas, coarse to
//                 fine over a renderer pyramid; R = k sigma_r^2 (J^T J)^-1 with sigma_r from
//                 the final residual (so R grows with image noise) and k the residual's
//                 correlation area (the blur correlates neighbouring pixels).
//   direct        ours, for frames the prediction did not draw (issue 12): Gauss-Newton on
//                 the raw intensities against a photometric model of the render fitted in
//                 the same step (a gain and an offset per temperature group, the sky as a
//                 plane), robust per-pixel weights, and the Jacobian from one render per
//                 iteration (the model's image gradient times the flow of the surface point
//                 each pixel sees); R from the weighted residual and the photometric
//                 parameters marginalised out; the measurement's sensitivities B to the
//                 filter's consider parameters (camera calibration, model scale, shape).
//                 The levels, the acquisition and the tolerances are gauss_newton's.
//   sigma_point   the unscented variant of section 5.2.2: 2n+1 sigma points from the
//                 covariance (at least the difference step apart), their 13 tiles a
//                 statistical linearisation of the image; a jump to the minimum of the full
//                 normal equations (5.2.2's separable quadratic through the 13 scores left
//                 the prediction's error in place), the spread shrunk around it, repeated;
//                 R = sigma_r^2 (J^T J)^-1.
// Failures are statuses with a reason, never exceptions (an exception means misuse: a
// renderer pyramid that lacks a configured level).
#include <prenav/geo/relative_pose.hpp>
#include <prenav/io/enum_names.hpp>
#include <prenav/update/pose_renderer.hpp>
#include <prenav/vision/metrics.hpp>
#include <prenav/vision/occlusion.hpp>

#include <opencv2/core.hpp>

#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace prenav::io {
class ConfigNode;
}

namespace prenav::update {

enum class SearchKind { kThesis, kGaussNewton, kSigmaPoint, kDirect };
inline constexpr io::EnumName<SearchKind> kSearchNames[] = {
    {SearchKind::kThesis, "thesis"},
    {SearchKind::kGaussNewton, "gauss_newton"},
    {SearchKind::kSigmaPoint, "sigma_point"},
    {SearchKind::kDirect, "direct"}};
const char* search_name(SearchKind kind);
SearchKind search_from_name(const std::string& name);  // std::invalid_argument if unknown
std::vector<std::string> search_names();

enum class UpdateStatus {
  kOk,
  kInvalidFrame,     // empty frame or a size the renderers do not match
  kNoTarget,         // the frame is featureless, or the best render does not match it
  kAllTilesEmpty,    // the tanker is outside every rendered tile at the prediction
  kLostTarget,       // the search walked the tanker out of the view
  kIterationCap,     // the search did not converge within its iteration cap
  kCovarianceNotPd,  // the prior covariance has no Cholesky factor
  kUnobservable,     // the final information matrix is singular: no finite R
  kOccluded,         // the best render leaves a compact part of the frame unexplained
  kPartsDisagree,    // the airframe's parts give fits that disagree, and excluding one does
                     // not resolve it (DirectConfig::part_separation)
};
inline constexpr io::EnumName<UpdateStatus> kUpdateStatusNames[] = {
    {UpdateStatus::kOk, "ok"},
    {UpdateStatus::kInvalidFrame, "invalid_frame"},
    {UpdateStatus::kNoTarget, "no_target"},
    {UpdateStatus::kAllTilesEmpty, "all_tiles_empty"},
    {UpdateStatus::kLostTarget, "lost_target"},
    {UpdateStatus::kIterationCap, "iteration_cap"},
    {UpdateStatus::kCovarianceNotPd, "covariance_not_pd"},
    {UpdateStatus::kUnobservable, "unobservable"},
    {UpdateStatus::kOccluded, "occluded"},
    {UpdateStatus::kPartsDisagree, "parts_disagree"}};
const char* status_name(UpdateStatus status);

struct ThesisSearchConfig {
  vision::Metric coarse_metric = vision::Metric::kSsd;
  vision::Metric fine_metric = vision::Metric::kSsd;  // gradient: section 4.1.4's option
  double fine_fraction = 0.1;                         // 10% (section 3.2.2)
  int max_iterations = 300;
  enum class RFit { kGaussian, kParabola } r_fit = RFit::kGaussian;
  int downscale = 1;  // which renderer of the pyramid
};

inline constexpr io::EnumName<ThesisSearchConfig::RFit> kRFitNames[] = {
    {ThesisSearchConfig::RFit::kGaussian, "gaussian"},
    {ThesisSearchConfig::RFit::kParabola, "parabola"}};

struct GaussNewtonConfig {
  // Coarse to fine: levels L use downscales 2^(L-1), ..., 2, 1; each needs a renderer.
  std::vector<int> downscales{4, 2, 1};
  std::vector<int> max_iterations{8, 6, 8};  // per level
  // Blur of each level (its own pixels): wider at the coarse levels widens the basin of
  // convergence; the finest level keeps the thesis's 1 px.
  std::vector<double> blur_sigma_px{2.0, 1.5, 1.0};
  bool central_differences = true;  // false: one-sided, 7 tiles per iteration instead of 13
  // The coarsest level the prior needs: a level of downscale d is skipped when the prior's
  // largest sigma (pivot coordinates) is within start_basin_fd_steps * d full-resolution
  // difference steps of the prediction on every axis (the finer level's basin already holds
  // it). The difference steps are a fraction of a full-resolution pixel, so this is a
  // pixel-scale test: a tracking prior of centimetres starts at full resolution. 0: always
  // start at the coarsest level.
  double start_basin_fd_steps = 8.0;
  // Tracking (the prior needs no coarsest level, see above): on the finest level a Jacobian
  // is kept (the chord method) once the steps are below one difference step, and those
  // iterations render the nominal tile only while they decrease the cost; a rise renders a
  // fresh 13-tile Jacobian. Over such short steps the Jacobian barely changes, so this
  // converges about as fast as Gauss-Newton for a 13th of the renders. Iterations: up to
  // twice max_iterations on that level.
  bool tracking_reuse_jacobian = true;
  // Central-difference steps at full resolution [m m m rad rad rad]; a level of downscale d
  // uses d times these (one step moves edges by a fraction of that level's pixel).
  geo::Vec6 fd_step =
      (geo::Vec6() << 0.05, 0.05, 0.2, 1.7453292519943e-3, 1.7453292519943e-3, 1.7453292519943e-3)
          .finished();           // 0.1 deg to 14 digits (the calibrated searches' exact value)
  double lambda0 = 1e-3;         // Marquardt damping, relative to diag(J^T J)
  double step_tolerance = 0.05;  // converged when every |step_k| < tol * fd_step_k * d
  double coarse_step_tolerance = 0.5;  // the same, on the levels before the finest
  double max_step_sigma = 2.0;         // trust region: |step| <= this many prior sigmas per axis
  // Acquisition (a prior wider than the coarsest level's basin, e.g. thesis 4.2.2's 5 m / 2 deg
  // initial error): before the levels, a silhouette pre-alignment on the coarsest level.
  // Moments of the blurred gradient magnitude of the frame and of the rendered prediction
  // (centroid -> bearing, log spread -> range, principal axis -> roll about the boresight)
  // with their Jacobian from one 13-tile atlas per step, combined with the prior in a
  // regularised Gauss-Newton step (4 features cannot fix 6 degrees of freedom alone).
  // Runs when the prior's largest position sigma (pivot coordinates) exceeds
  // prealign_min_sigma_m; 0 iterations disables it.
  // R = k sigma_r^2 (J^T J)^-1 with sigma_r^2 = final residual per pixel + this^2, in the
  // feature space (normalised intensity, unit variance): the rasterisation's edge error that a
  // noise-free synthetic match leaves out of its residual (calibrated, see
  // gauss_newton_search.cpp).
  double min_residual_sigma = 0.06;
  int prealign_iterations = 6;
  // ... and with such a prior a result that correlates with the frame less than this (a
  // false basin: the same model matches at ~1, the mismatch scenario's FlightGear model at
  // ~0.5, false matches of 4.2.2 at ~0.4) is searched again from the prior's sigma points;
  // the best-correlated result wins.
  double prealign_retry_correlation = 0.9;
  double prealign_min_sigma_m = 4.0;
};

// The direct search's own settings (its levels, blurs, iteration caps, tolerances and the
// acquisition are GaussNewtonConfig's).
struct DirectConfig {
  enum class Loss { kLeastSquares, kHuber, kTukey };
  // The finest level's loss (the coarse levels use Huber unless least squares is asked for:
  // convex, so the basin stays wide). Tukey's biweight gives zero weight to residuals beyond
  // tukey_c scale units; near convergence on a noise-free frame that includes the edges still
  // a fraction of a pixel off, which carry the pose: the search stalls 5-10 mm short
  // (test/update/r_calibration_test.cpp), so Huber is the default.
  Loss loss = Loss::kHuber;
  double huber_k = 1.345;  // scale units (95% efficiency under Gaussian noise)
  double tukey_c = 4.685;  // scale units (95% efficiency)
  // The scale of the residuals is 1.4826 MAD over the informative pixels (model gradient
  // above this, 8-bit levels per pixel of the level: well above what sensor noise leaves
  // after the blur, far below an edge's tens of levels per pixel).
  double informative_gradient = 2.0;
  double min_scale = 1.0;  // 8-bit levels: the scale's floor (a noise-free synthetic frame)
  // R = k sigma_r^2 (J^T W J)_schur^-1 with sigma_r the weighted residual RMS, at least this
  // (8-bit levels): what a noise-free synthetic match leaves out of its residual - the
  // renderer's aliased edges, the 4-6 mm and 0.005-0.01 deg of such a match. Calibrated like
  // min_residual_sigma (test/update/r_calibration_test.cpp: pooled mean e^T R^-1 e 6.7 over
  // five cases; 3 levels gave 15).
  double min_residual_sigma = 6.0;
  bool group_gains = true;       // one gain and offset per temperature group (else one)
  bool background_plane = true;  // the sky as a plane in the image (else a constant)
  int min_group_px = 30;         // a smaller group joins the airframe's (level pixels)
  // The pixels compared: the model's bounding box when the level starts, grown by the blur's
  // reach and this margin (full-resolution pixels) for the search's moves; within it every
  // pixel near an edge of the model and a 3 x 3 grid of the rest.
  int roi_margin_px = 24;
  // On the finest level, after at least one accepted step there: a step shorter on every axis
  // than this fraction of the standard deviation the frame gives that axis (the image part of
  // R at the linearisation it was solved on) is taken without the render that would only
  // confirm it; R and the rest come from that linearisation. What skipping the confirmation
  // can cost is a fraction of the step (the one-render Jacobian's error), so under half a
  // sigma it stays well inside R. A fixed step threshold would not: on noise-free frames,
  // where R is millimetres, even 0.1 difference step unconfirmed raised the pooled NEES of
  // r_calibration_test from 6.6 to 7.0. On realistic frames it saves a render and a
  // linearisation in most updates. 0: every step is rendered and compared.
  double final_step_sigma = 0.5;
  bool consider = true;  // fill RelativePoseMeasurement::B (filter.consider)
  // The wing's bend as a parameter of the fit (issue 20 s.2): the tips' deflection beyond the
  // model's, along the bend profile of render::wing_span_weights (0 at the root, quadratic to
  // the tip), fitted with the photometric parameters and marginalised out of the pose (the
  // Schur complement; the robust weights then recomputed from the whole model's residuals),
  // instead of a pose bias inflated for every run. Its Jacobian is the
  // translation's along the bend: a surface point q of the wing moves by
  // -((|y_L| - root) / (tip - root))^2 z_L per metre (up), for q with |y_L| beyond the root and
  // x_L forward of the wing's aftmost vertex (the tailplane lies aft of it). Needs the
  // renderer's wing span (PoseRenderer::model_wing_span_L_m); without it, not fitted.
  bool wing_bend = true;
  // Fault detection and exclusion over the airframe's parts (issue 20 s.2; direct_parts.cpp):
  // the final fit is solved again without each part of the airframe - the pixels whose
  // lead-frame surface point lies on the left of it (y_L < -part_root_m: the left wing and
  // tailplane), on its right, or between, forward or aft of the rotation pivot (the fore
  // fuselage; the aft fuselage and the fin) - and each such sub-fit is compared with the full
  // one (solution separation): delta^T C^-1 delta against the chi2(6) quantile of
  // part_false_alarm, C the covariance of the separation under no fault: the image noise
  // (k sigma_r^2 (A_sub^-1 - A^-1), nested least squares), each part's rigid placement error
  // against the model (part_sigma_m per axis of translation, part_sigma_deg of rotation about
  // the part's centroid) and a floor per axis (part_floor_m, part_floor_deg). When a part
  // disagrees and the others agree without it, the search runs again without its pixels
  // (the measurement leaves it out); otherwise the update fails as parts_disagree.
  // Off by default, and the defaults are a tight budget (a model that matches its airframe's
  // parts to centimetres): on the realistic frames of both truth generators the parts of the
  // truth airframe sit farther from the model's than that: with a looser one (0.1 m, 0.3 deg)
  // the test excluded a part in 26-48 % of frames; a budget that covers them (with a floor of
  // 5 cm / 0.1 deg) no longer detected a wing displaced 1.2 m (README, "Image update").
  bool part_separation = false;
  double part_root_m = 2.0;        // the wings' roots: the fuselage's half width (m)
  double part_sigma_m = 0.02;      // 1 sigma per axis of a part's placement error (m)
  double part_sigma_deg = 0.05;    // ... and of its rotation about its centroid (deg)
  double part_floor_m = 0.0;       // a floor of the separation's sigma per axis (m)
  double part_floor_deg = 0.0;     // ... (deg)
  double part_false_alarm = 1e-3;  // per part tested and frame
  int min_part_px = 100;           // informative pixels (level pixels) a part needs to be tested
  // Internal (not a configuration key): the part (1-4, part_of() in direct_search_parts.hpp)
  // the search leaves out when it searches again after an exclusion; 0 none.
  int exclude_part = 0;
};

inline constexpr io::EnumName<DirectConfig::Loss> kLossNames[] = {
    {DirectConfig::Loss::kLeastSquares, "least_squares"},
    {DirectConfig::Loss::kHuber, "huber"},
    {DirectConfig::Loss::kTukey, "tukey"}};

struct SigmaPointConfig {
  double kappa = -3.0;  // spread sqrt(n + kappa) prior sigmas (n = 6)
  int max_iterations = 25;
  double min_shrink = 0.3;       // the spread shrinks at most to this fraction per iteration
  double step_tolerance = 0.05;  // converged when every |step_k| < tol * fd_step_k
  geo::Vec6 fd_step = GaussNewtonConfig{}.fd_step;
  // Floor of the residual sigma in R (normalised intensity). Calibrated like
  // GaussNewtonConfig's, on its own draws (30 noise-free tracking updates each at pre-contact
  // and contact, seeds 101-102 of test/update/calibration.hpp): with 0.06 the pooled mean
  // e^T R^-1 e was 5.13 for 6, so 0.06 sqrt(5.13 / 6). Validated on other seeds and poses in
  // test/update/sigma_point_search_test.cpp.
  double min_residual_sigma = 0.0555;
  int downscale = 1;
};

struct UpdateConfig {
  SearchKind search = SearchKind::kGaussNewton;
  vision::MetricConfig metric;  // metric of gauss_newton and sigma_point
  // The searches rotate the lead about this point of the lead frame (m), not about its origin
  // at the nose tip: rotations about the nose mimic translations (a long valley in the cost,
  // the thesis's x-pitch finding), rotations about the middle of the airframe do not. Results
  // and R are in geo::RelativePose's coordinates all the same. Unset: the model's
  // (render::Mesh::rotation_pivot_L_m: its sidecar's, else the middle of its bounds).
  std::optional<geo::Vec3> rotation_pivot_L_m;
  double min_frame_stddev = 2.0;  // 8-bit levels; below: a featureless frame
  double min_correlation = 0.3;   // normalised correlation of the best render and frame
  // Variance floor of R [m^2 x3, rad^2 x3]: what the model and the renderer can represent
  // (a perfect synthetic match would otherwise report R ~ 0).
  // Calibrated with min_residual_sigma (test/update/r_calibration_test.cpp, see
  // image_update.cpp): 1 mm, 1 mm, 2 mm, 0.002 deg.
  geo::Vec6 r_floor_sigma =
      (geo::Vec6() << 0.001, 0.001, 0.002, 3.4906585039887e-5, 3.4906585039887e-5,
       3.4906585039887e-5)
          .finished();  // 0.002 deg to 14 digits (the calibration's exact value)
  // Model uncertainty, added to R (every search): how well the predicted model represents the
  // real tanker. A model (1 + e) times the real one about its origin renders exactly like the
  // real one at s_c / (1 + e): the measured s_c is biased by -e s_c, so a scale sigma of
  // model_scale_sigma adds model_scale_sigma^2 s_c s_c^T to the position block. Shape
  // differences tilt the best fit: model_attitude_sigma per axis. Both 0 when the frames come
  // from the predicted model itself.
  double model_scale_sigma = 0.0;     // fraction
  double model_attitude_sigma = 0.0;  // rad
  // After every successful search: refuse the result when the best render leaves a compact
  // part of the frame unexplained (glare, the boom across the view; vision/occlusion.hpp).
  vision::OcclusionConfig occlusion;
  ThesisSearchConfig thesis;
  GaussNewtonConfig gauss_newton;
  DirectConfig direct;
  SigmaPointConfig sigma_point;

  /// The `update` mapping of config/update.yaml (degrees at this edge).
  static UpdateConfig from_config(const io::ConfigNode& node);
  /// The renderer downscales the configured search needs.
  std::vector<int> required_downscales() const;
  /// Whether the search needs the renderers' geometry outputs (RendererConfig).
  bool needs_geometry() const { return search == SearchKind::kDirect; }
};

struct UpdateResult {
  UpdateStatus status = UpdateStatus::kOk;
  std::string reason;                        // empty when ok
  geo::RelativePoseMeasurement measurement;  // valid when ok()
  int render_calls = 0;                      // atlases rendered
  int tiles_rendered = 0;                    // poses rendered
  int iterations = 0;
  double latency_s = 0.0;  // wall time of the whole update
  // Of it (direct search; 0 for the others): the renderer's draw and readback
  // (render::Atlas::draw_s, readback_s), and the scoring - the photometric fit, the
  // Jacobian and the normal equations of every render. The rest is the solve (the steps,
  // the region of interest, R and the consider sensitivities, the occlusion check).
  double render_s = 0.0;
  double readback_s = 0.0;
  double score_s = 0.0;
  double final_score = 0.0;  // metric of the best render against the frame
  double correlation = 0.0;  // normalised correlation of it (ssd, gradient; direct: of the fit)
  double residual_sigma = std::numeric_limits<double>::quiet_NaN();   // direct: 8-bit levels
  double inlier_fraction = std::numeric_limits<double>::quiet_NaN();  // direct: weight > 0.5
  // The occlusion check of the final pose (NaN when the search failed before it).
  double unexplained_fraction = std::numeric_limits<double>::quiet_NaN();
  // Direct search, once its final fit ran: the pixels that fit down-weighted (IRLS weight
  // below half: clouds at an edge, parts the model lacks, occluders), 255 in a CV_8U mask at
  // the finest level's resolution; empty otherwise. Shown by viz/overlay.hpp, never read by
  // the estimator.
  cv::Mat downweighted;
  // Direct search, part separation (DirectConfig::part_separation): the parts tested, the
  // largest separation statistic among them (chi2 with 6 dof; NaN when none was tested), and
  // the part excluded from the measurement (-1: none; 0 fore fuselage, 1 aft fuselage and fin,
  // 2 left, 3 right).
  int parts_tested = 0;
  // Direct search with DirectConfig::wing_bend: the fitted tip deflection beyond the model's
  // (m, up; NaN when not fitted).
  double wing_bend_m = std::numeric_limits<double>::quiet_NaN();
  double part_statistic = std::numeric_limits<double>::quiet_NaN();
  int excluded_part = -1;
  bool ok() const { return status == UpdateStatus::kOk; }
};

namespace detail {
struct DirectMaps;  // the direct search's per-level lens maps (search.hpp)
}

class ImageUpdater {
 public:
  /// `renderers` must hold one renderer for each of config.required_downscales() (extra ones
  /// are ignored); std::invalid_argument otherwise. Renderers are not owned.
  ImageUpdater(UpdateConfig config, std::vector<PoseRenderer*> renderers);

  /// One image update. `frame`: the camera image at full resolution, frame_size() (8-bit
  /// gray/BGR, or float on the 8-bit scale); each level sees it area-averaged to its tiles.
  UpdateResult update(const geo::RelativePose& predicted, const geo::Mat6& covariance,
                      const cv::Mat& frame, double t_s = 0.0);

  const UpdateConfig& config() const { return config_; }
  /// The camera frame size the renderers imply.
  cv::Size frame_size() const { return frame_size_; }

 private:
  PoseRenderer& level(int downscale) const;
  UpdateConfig config_;
  std::vector<PoseRenderer*> renderers_;
  cv::Size frame_size_;
  std::shared_ptr<const detail::DirectMaps> direct_maps_;  // built once (direct search)
};

}  // namespace prenav::update
