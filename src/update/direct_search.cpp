// The direct search (UpdateConfig::search = direct; issue 12): Gauss-Newton on the raw
// intensities of the frame against a photometric model of one render per iteration.
//
// At a pose x the renderer gives, per pixel, the emission of each temperature group and the
// lead-frame point the pixel sees. The model image is linear in its photometric parameters:
//   m(u) = sum_g (a_g E_g(u) + b_g 1_g(u)) + (1 - c(u)) (k0 + k1 u' + k2 v')
// (E_g: group g's emission, 1_g its coverage, c the model's coverage, u' v' centred pixel
// coordinates), everything blurred by the level's blur as the frame is. The gains and
// offsets absorb the camera's gain and level (AGC, drift) and how far each class of parts
// (airframe, engines, exhaust) is off the model's temperatures; the plane absorbs the sky's
// gradient. The parameters are fitted by iteratively reweighted least squares at each pose
// (variable projection: the pose step sees them marginalised out).
//
// The pose Jacobian needs no perturbed renders: a pose change delta moves the surface point
// p_c = s_c + C_L_c q seen at u by dp_c = ds + dphi x (C_L_c (q - p)) (the pivot p), which
// moves its image by du = (du/dp_c) dp_c, so dm/ddelta = grad m(u) . du/ddelta. Off the
// silhouette (where the blurred edge still has a gradient) q is the normalised-convolution
// average of the nearby surface points. One render per iteration instead of 13.
//
// Robust weights: Huber (convex, bounded influence) with the scale from the MAD of the
// informative pixels' residuals, so clouds at an edge, parts the model lacks and occluders
// pull the pose far less than their squared residuals would (DirectConfig::loss).
//
// R = k sigma_r^2 (J^T W J - J^T W P (P^T W P)^-1 P^T W J)^-1: the weighted residual and the
// photometric parameters P marginalised (the Schur complement), k the blur's correlation
// area. B, the sensitivity to the filter's consider parameters: the same least-squares
// solve applied to the image displacement each calibration error causes (focal length:
// (u - c) e; principal point: a shift; distortion: e (D(u) - u)), and in closed form for a
// camera rotation, the model's scale and the shape's pose bias.
#include <prenav/geo/units.hpp>
#include <prenav/render/model.hpp>
#include <prenav/update/robust_scale.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "search.hpp"
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace prenav::update::detail {

namespace {

using MatX = Eigen::MatrixXd;
using VecXf = Eigen::VectorXf;
using VecX = Eigen::VectorXd;
using Loss = DirectConfig::Loss;

constexpr int kMaxGroups = 4;
// A rejected step shorter than this many difference steps is the rasterisation's floor.
constexpr double kFloorSteps = 0.5;

// rho(r) / scale^2 and the IRLS weight of a residual in scale units.
double loss_rho(Loss loss, double t, const DirectConfig& c) {
  const double a = std::abs(t);
  switch (loss) {
    case Loss::kLeastSquares:
      return 0.5 * t * t;
    case Loss::kHuber:
      return a <= c.huber_k ? 0.5 * t * t : c.huber_k * (a - 0.5 * c.huber_k);
    case Loss::kTukey: {
      const double k2 = c.tukey_c * c.tukey_c;
      if (a >= c.tukey_c) return k2 / 6.0;
      const double s = 1.0 - (t * t) / k2;
      return k2 / 6.0 * (1.0 - s * s * s);
    }
  }
  return 0.5 * t * t;
}

double loss_weight(Loss loss, double t, const DirectConfig& c) {
  const double a = std::abs(t);
  switch (loss) {
    case Loss::kLeastSquares:
      return 1.0;
    case Loss::kHuber:
      return a <= c.huber_k ? 1.0 : c.huber_k / a;
    case Loss::kTukey: {
      if (a >= c.tukey_c) return 0.0;
      const double s = 1.0 - (t * t) / (c.tukey_c * c.tukey_c);
      return s * s;
    }
  }
  return 1.0;
}

// The compared region of one level, fixed while the level iterates so costs compare: the
// rect (the model's box grown by the margin), the blurs' support around it, and the pixels
// of the rect that enter the fit - every pixel within reach of an edge of the model (the
// edges move with the pose: they carry its information) and one pixel in kGrid x kGrid of
// the rest, standing for the kGrid^2 around it (they carry the photometric parameters).
constexpr int kGrid = 3;
// The band's slack (the level's pixels): the ROI is rebuilt once the accepted steps have
// moved the model's image by more than this since it was made.
constexpr double kSlackPx = 2.0;

struct Roi {
  cv::Rect rect;            // in the level's pixels
  cv::Rect ext;             // rect grown by the blur's reach (the blurs' support)
  std::vector<int> ys, xs;  // the selected pixels, rows and columns in rect (row-major order)
  VecXf mult;               // how many pixels each stands for (1, or kGrid^2)
};

using MatXf = Eigen::MatrixXf;

// Everything one pose's render gives the search (one linearisation), over the ROI's pixels.
struct Linearisation {
  int p = 0;             // photometric parameters
  MatXf M;               // n x (6 + p): the pose Jacobian (pivot coordinates), the basis
  VecXf f;               // the blurred frame
  VecX theta;            // the fitted photometric parameters
  VecXf r;               // residual m - f
  VecXf w;               // robust weights (times the pixels' multiplicity)
  VecXf valid;           // multiplicity, or 0 near an articulated part
  VecXf gx, gy;          // model gradient (levels per pixel)
  cv::Mat model;         // the fitted model over the rect (CV_32F)
  cv::Mat coverage;      // the model's coverage in rect (CV_8U, 255 covered)
  double scale = 1.0;    // the robust scale used (levels)
  double cost = 0.0;     // sum mult rho(r / scale) scale^2
  double wrr = 0.0;      // sum w r^2
  double wsum = 0.0;     // sum w
  bool touches = false;  // the model reaches the edge of rect: the ROI must grow
  int silhouette_px = 0;
  Eigen::AlignedBox3f box_L;  // the lead-frame box of the surface points seen
  // The normal equations (Schur complement over the photometric parameters) and gradient.
  Mat6 A = Mat6::Zero();
  Vec6 g = Vec6::Zero();
  MatX CinvBt;  // (P^T W P)^-1 P^T W J, p x 6
};

// What a render's coverage gives every later step, from one pass over its surface output
// (instead of a channel copy, a threshold, a count, a bounding rect and a box, each a pass).
struct Coverage {
  int count = 0;              // covered pixels
  cv::Rect box;               // their bounding rect (tile pixels)
  Eigen::AlignedBox3f box_L;  // the lead-frame box of the surface points seen
  cv::Size tile;
};

Coverage coverage_of(const cv::Mat& surface) {
  Coverage c;
  c.tile = surface.size();
  int x0 = surface.cols, y0 = surface.rows, x1 = -1, y1 = -1;
  for (int y = 0; y < surface.rows; ++y) {
    const auto* q = surface.ptr<cv::Vec4f>(y);
    for (int x = 0; x < surface.cols; ++x) {
      if (!(q[x][3] > 0.5f)) continue;
      ++c.count;
      x0 = std::min(x0, x);
      x1 = std::max(x1, x);
      y0 = std::min(y0, y);
      y1 = std::max(y1, y);
      c.box_L.extend(Eigen::Vector3f(q[x][0], q[x][1], q[x][2]));
    }
  }
  if (c.count > 0) c.box = cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
  return c;
}

// The ROI of a render (its 8-bit image and coverage) for a level.
Roi make_roi(const cv::Mat& image, const Coverage& coverage, int margin_px, int reach_px,
             double sigma) {
  const cv::Rect box = coverage.box;
  const cv::Rect tile(0, 0, coverage.tile.width, coverage.tile.height);
  Roi roi;
  const int grow = margin_px + reach_px;
  roi.rect =
      cv::Rect(box.x - grow, box.y - grow, box.width + 2 * grow, box.height + 2 * grow) & tile;
  roi.ext = cv::Rect(roi.rect.x - reach_px, roi.rect.y - reach_px, roi.rect.width + 2 * reach_px,
                     roi.rect.height + 2 * reach_px) &
            tile;
  // Edges: where the render changes between neighbours (silhouette, parts against parts),
  // grown by the blur's reach and the margin the pose may move within the level.
  cv::Mat edges;
  cv::morphologyEx(image(roi.rect), edges, cv::MORPH_GRADIENT, cv::Mat());
  edges = edges > 0;
  // The blurred edge's gradient reaches 3 sigma (a pixel for the Scharr kernel).
  const int band = static_cast<int>(std::ceil(3.0 * sigma + 1.0 + kSlackPx));
  cv::dilate(edges, edges,
             cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * band + 1, 2 * band + 1)));
  const int w = roi.rect.width;
  std::vector<float> mult;
  roi.ys.reserve(static_cast<std::size_t>(roi.rect.area()));
  roi.xs.reserve(static_cast<std::size_t>(roi.rect.area()));
  for (int y = 0; y < roi.rect.height; ++y) {
    const std::uint8_t* e = edges.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      if (e[x] != 0) {
        roi.ys.push_back(y);
        roi.xs.push_back(x);
        mult.push_back(1.0f);
      } else if (y % kGrid == kGrid / 2 && x % kGrid == kGrid / 2) {
        roi.ys.push_back(y);
        roi.xs.push_back(x);
        mult.push_back(static_cast<float>(kGrid * kGrid));
      }
    }
  }
  roi.mult = Eigen::Map<const VecXf>(mult.data(), static_cast<Eigen::Index>(mult.size()));
  return roi;
}

// The robust weights of a linearisation on ROI `from` carried to the pixels of ROI `to` (a new
// ROI after the pose moved past the band's slack): each pixel's weight factor where `from`
// had it, 1 where it did not, times its multiplicity in `to`. The fit then starts from the
// weights it had converged to, as it does on an unchanged ROI, instead of from scratch.
VecXf carry_weights(const Roi& from, const VecXf& w_from, const Roi& to, cv::Size tile) {
  cv::Mat f(tile, CV_32F, cv::Scalar(-1.0f));
  for (std::size_t k = 0; k < from.ys.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    f.ptr<float>(from.rect.y + from.ys[k])[from.rect.x + from.xs[k]] = w_from(i) / from.mult(i);
  }
  VecXf w(static_cast<Eigen::Index>(to.ys.size()));
  for (std::size_t k = 0; k < to.ys.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    const float c = f.ptr<float>(to.rect.y + to.ys[k])[to.rect.x + to.xs[k]];
    w(i) = (c < 0.0f ? 1.0f : c) * to.mult(i);
  }
  return w;
}

// A CV_32F image of ext's size, blurred and cropped to rect.
cv::Mat blurred_in_rect(const cv::Mat& img_ext, const Roi& roi, double sigma) {
  cv::Mat b;
  if (sigma > 0.0) {
    cv::GaussianBlur(img_ext, b, cv::Size(), sigma, sigma, cv::BORDER_REPLICATE);
  } else {
    b = img_ext;
  }
  return b(
      cv::Rect(roi.rect.x - roi.ext.x, roi.rect.y - roi.ext.y, roi.rect.width, roi.rect.height));
}

// A rect-sized float image at the ROI's pixels.
void gather(const cv::Mat& img, const Roi& roi, float* out) {
  CV_Assert(img.type() == CV_32F && img.size() == roi.rect.size());
  // Row pointers by step (no division per pixel: this runs over every basis image).
  const auto* data = img.ptr<std::uint8_t>(0);
  const std::size_t step = img.step[0];
  const std::size_t n = roi.ys.size();
  for (std::size_t k = 0; k < n; ++k) {
    out[k] = reinterpret_cast<const float*>(data +
                                            static_cast<std::size_t>(roi.ys[k]) * step)[roi.xs[k]];
  }
}

// Z^T Z of the columns of Z, from float data, as a double matrix. Z is tall and narrow
// (~1e4 x 10-16): a general symmetric rank-k product spent most of its time packing, and one
// dot product per column pair over all rows re-read each column from the second-level cache
// m times; in blocks of rows that stay in the first-level cache every pair is read from there
// (measured per tracking update: median 9.3 -> 8.7 ms pre-contact, 10.7 -> 9.9 ms contact).
MatX gram(const MatXf& Z) {
  constexpr Eigen::Index kBlock = 512;  // 512 rows x 16 columns x 4 bytes = 32 KiB
  const Eigen::Index m = Z.cols(), n = Z.rows();
  MatXf H = MatXf::Zero(m, m);
  for (Eigen::Index r0 = 0; r0 < n; r0 += kBlock) {
    const Eigen::Index rows = std::min(kBlock, n - r0);
    const auto Zb = Z.middleRows(r0, rows);
    for (Eigen::Index j = 0; j < m; ++j) {
      for (Eigen::Index i = j; i < m; ++i) H(i, j) += Zb.col(i).dot(Zb.col(j));
    }
  }
  MatX Hd = H.cast<double>();
  Hd.triangularView<Eigen::StrictlyUpper>() = Hd.transpose();
  return Hd;
}

// The robust scale of a linearisation's residuals: 1.4826 MAD over the informative pixels
// (all valid ones when too few are), at least min_scale.
double scale_of(const Linearisation& L, const DirectConfig& dc) {
  const auto n = L.r.size();
  std::vector<double> abs_r;
  abs_r.reserve(static_cast<std::size_t>(n));
  const double g2 = dc.informative_gradient * dc.informative_gradient;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (L.valid(i) > 0.0f && L.gx(i) * L.gx(i) + L.gy(i) * L.gy(i) > g2) {
      abs_r.push_back(std::abs(L.r(i)));
    }
  }
  if (abs_r.size() < 32) {
    abs_r.clear();
    for (Eigen::Index i = 0; i < n; ++i) {
      if (L.valid(i) > 0.0f) abs_r.push_back(std::abs(L.r(i)));
    }
  }
  return std::max(dc.min_scale, robust_sigma(abs_r));
}

// sum mult rho(r / scale) scale^2 over the valid pixels.
double cost_of(const Linearisation& L, Loss loss, double scale, const DirectConfig& dc) {
  double c = 0.0;
  for (Eigen::Index i = 0; i < L.r.size(); ++i) {
    if (L.valid(i) > 0.0f) c += L.valid(i) * loss_rho(loss, L.r(i) / scale, dc);
  }
  return c * scale * scale;
}

// The photometric fit at fixed geometry, `passes` of IRLS from the weights in L->w: theta,
// the model over the rect, r, gradient, scale, weights.
void fit_photometric(Linearisation* L, const Roi& roi, const std::vector<cv::Mat>& basis, Loss loss,
                     double fixed_scale, int passes, const DirectConfig& dc) {
  const auto n = static_cast<Eigen::Index>(L->f.size());
  const int p = L->p;
  MatXf Z(n, p + 1);
  cv::Mat gx, gy;
  for (int pass = 0; pass < passes; ++pass) {
    const VecXf sw = L->w.cwiseSqrt();
    Z.leftCols(p) = sw.asDiagonal() * L->M.rightCols(p);
    Z.col(p) = sw.cwiseProduct(L->f);
    const MatX H = gram(Z);
    MatX C = H.topLeftCorner(p, p);
    C.diagonal().array() += 1e-9 * std::max(1.0, C.diagonal().maxCoeff());
    L->theta = C.ldlt().solve(H.col(p).head(p));
    L->r = L->M.rightCols(p) * L->theta.cast<float>() - L->f;
    // The model over the rect and its gradient (Scharr, levels per pixel).
    L->model = cv::Mat::zeros(roi.rect.size(), CV_32F);
    for (int k = 0; k < p; ++k)
      cv::scaleAdd(basis[static_cast<std::size_t>(k)], L->theta(k), L->model, L->model);
    cv::Scharr(L->model, gx, CV_32F, 1, 0, 1.0 / 32.0, 0.0, cv::BORDER_REPLICATE);
    cv::Scharr(L->model, gy, CV_32F, 0, 1, 1.0 / 32.0, 0.0, cv::BORDER_REPLICATE);
    gather(gx, roi, L->gx.data());
    gather(gy, roi, L->gy.data());
    L->scale = fixed_scale > 0.0 ? fixed_scale : scale_of(*L, dc);
    for (Eigen::Index i = 0; i < n; ++i) {
      L->w(i) = L->valid(i) * static_cast<float>(loss_weight(loss, L->r(i) / L->scale, dc));
    }
  }
  L->cost = cost_of(*L, loss, L->scale, dc);
}

// One render at x (gt, its coverage mask): the basis, the photometric fit, the pose Jacobian
// and the normal equations. `w0`: starting weights of the photometric fit (the last
// linearisation's on this ROI), or null.
void linearise(const Context& ctx, const PoseRenderer& renderer, const RelativePose& x,
               const GeometryTile& gt, const Coverage& coverage, const cv::Mat& frame_blur,
               const Roi& roi, double sigma, Loss loss, double fixed_scale, const VecXf* w0,
               Linearisation* L) {
  const DirectConfig& dc = ctx.cfg.direct;
  const cv::Mat surf = gt.surface(roi.ext);
  const cv::Mat groups = gt.groups(roi.ext);
  cv::Mat cov;
  cv::extractChannel(surf, cov, 3);
  const auto n = static_cast<Eigen::Index>(roi.ys.size());

  // Temperature groups with enough pixels get their own gain and offset; the others join
  // the airframe's (group 0), or the largest group when the airframe is not in view.
  std::array<cv::Mat, kMaxGroups> g8;
  cv::split(groups, g8.data());
  std::array<int, kMaxGroups> count{};
  for (int g = 0; g < kMaxGroups; ++g) count[g] = cv::countNonZero(g8[g]);
  // Articulated parts (the boom, control surfaces) move on the real aircraft: no basis, and
  // the pixels within the blur's reach of them are left out.
  const int art = render::kArticulatedGroup;
  const bool any_articulated = count[art] > 0;
  count[art] = 0;
  std::array<int, kMaxGroups> target{};
  int base = 0;
  for (int g = 1; g < kMaxGroups; ++g) {
    if (count[g] > count[base]) base = g;
  }
  if (count[0] >= dc.min_group_px) base = 0;
  std::vector<int> kept;
  for (int g = 0; g < kMaxGroups; ++g) {
    if (g == art) continue;
    const bool own = dc.group_gains && count[g] >= dc.min_group_px;
    target[g] = own ? g : base;
    if (own || (g == base && count[g] > 0)) {
      if (std::find(kept.begin(), kept.end(), target[g]) == kept.end()) kept.push_back(target[g]);
    }
  }
  std::vector<cv::Mat> basis;
  for (int t : kept) {
    cv::Mat e = cv::Mat::zeros(roi.ext.size(), CV_32F), ind = e.clone();
    for (int g = 0; g < kMaxGroups; ++g) {
      if (g == art || target[g] != t || count[g] == 0) continue;
      cv::Mat gf;
      g8[g].convertTo(gf, CV_32F);
      e += gf;
      ind.setTo(1.0f, g8[g] > 0);
    }
    basis.push_back(blurred_in_rect(e, roi, sigma));
    basis.push_back(blurred_in_rect(ind, roi, sigma));
  }
  const cv::Mat bg = 1.0f - cov;
  basis.push_back(blurred_in_rect(bg, roi, sigma));
  if (dc.background_plane) {
    // Centred, unit-range coordinates keep the normal equations conditioned.
    const float cu = 0.5f * static_cast<float>(renderer.tile_size().width - 1);
    const float cv_ = 0.5f * static_cast<float>(renderer.tile_size().height - 1);
    const float s = 1.0f / static_cast<float>(std::max(1, renderer.tile_size().width));
    cv::Mat bu(roi.ext.size(), CV_32F), bv(roi.ext.size(), CV_32F);
    for (int y = 0; y < bu.rows; ++y) {
      const float* b = bg.ptr<float>(y);
      float* pu = bu.ptr<float>(y);
      float* pv = bv.ptr<float>(y);
      const float vy = (static_cast<float>(roi.ext.y + y) - cv_) * s;
      for (int xx = 0; xx < bu.cols; ++xx) {
        pu[xx] = b[xx] * (static_cast<float>(roi.ext.x + xx) - cu) * s;
        pv[xx] = b[xx] * vy;
      }
    }
    basis.push_back(blurred_in_rect(bu, roi, sigma));
    basis.push_back(blurred_in_rect(bv, roi, sigma));
  }
  L->p = static_cast<int>(basis.size());
  L->M.resize(n, kDof + L->p);
  for (int k = 0; k < L->p; ++k) {
    gather(basis[static_cast<std::size_t>(k)], roi, L->M.col(kDof + k).data());
  }
  L->f.resize(n);
  gather(frame_blur(roi.rect), roi, L->f.data());
  L->gx.resize(n);
  L->gy.resize(n);
  const cv::Rect in_ext(roi.rect.x - roi.ext.x, roi.rect.y - roi.ext.y, roi.rect.width,
                        roi.rect.height);
  L->valid = roi.mult;
  if (any_articulated) {
    cv::Mat moving = g8[art] > 0;
    const int rp = static_cast<int>(std::ceil(2.0 * sigma)) + 1;
    cv::dilate(moving, moving,
               cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * rp + 1, 2 * rp + 1)));
    const cv::Mat mv = moving(in_ext);
    for (Eigen::Index k = 0; k < n; ++k) {
      const auto u = static_cast<std::size_t>(k);
      if (mv.ptr<std::uint8_t>(roi.ys[u])[roi.xs[u]] != 0) L->valid(k) = 0.0f;
    }
    L->coverage = (cov(in_ext) > 0.5f) & (mv == 0);
  } else {
    L->coverage = cov(in_ext) > 0.5f;
  }
  L->silhouette_px = cv::countNonZero(L->coverage);
  L->box_L = coverage.box_L;
  // The model touching the rect's edge (where the tile does not end) means the ROI is stale.
  {
    const cv::Rect box = coverage.box;
    const cv::Rect tile(0, 0, coverage.tile.width, coverage.tile.height);
    L->touches = (box.x <= roi.rect.x && roi.rect.x > 0) ||
                 (box.y <= roi.rect.y && roi.rect.y > 0) ||
                 (box.br().x >= roi.rect.br().x && roi.rect.br().x < tile.width) ||
                 (box.br().y >= roi.rect.br().y && roi.rect.br().y < tile.height);
  }

  // Photometric fit: from the last weights on this ROI one pass does; from scratch three.
  if (w0 != nullptr && w0->size() == n) {
    L->w = w0->cwiseMin(L->valid);
    fit_photometric(L, roi, basis, loss, fixed_scale, 1, dc);
  } else {
    L->w = L->valid;
    fit_photometric(L, roi, basis, loss, fixed_scale, loss == Loss::kLeastSquares ? 1 : 3, dc);
  }

  // The surface point near every pixel: normalised convolution of the covered points over
  // the blur's reach plus a pixel.
  // (One blur of the four channels - the point and the coverage - at once.)
  const double sq = sigma + 1.0;
  cv::Mat sb;
  cv::GaussianBlur(surf, sb, cv::Size(), sq, sq, cv::BORDER_REPLICATE);
  const render::CameraIntrinsics cam = renderer.tile_camera();
  const Eigen::Matrix3f C = x.C_L_c.cast<float>();
  const Eigen::Vector3f s_c = x.s_c.cast<float>();
  const Eigen::Vector3f piv = ctx.pivot.p_L.cast<float>();
  const auto fx = static_cast<float>(cam.fx), fy = static_cast<float>(cam.fy);
  L->M.leftCols<kDof>().setZero();
  for (Eigen::Index k = 0; k < n; ++k) {
    const auto u = static_cast<std::size_t>(k);
    const int ey = roi.ys[u] + in_ext.y, ex = roi.xs[u] + in_ext.x;
    const cv::Vec4f& qb = sb.ptr<cv::Vec4f>(ey)[ex];
    const float cbv = qb[3];
    if (!(cbv > 1e-3f) || L->w(k) == 0.0f) continue;
    const float gxi = L->gx(k), gyi = L->gy(k);
    if (gxi == 0.0f && gyi == 0.0f) continue;
    const float ic = 1.0f / cbv;
    const Eigen::Vector3f q(qb[0] * ic, qb[1] * ic, qb[2] * ic);
    const Eigen::Vector3f pc = s_c + C * q;
    if (!(pc.z() > 1e-3f)) continue;
    const float iz = 1.0f / pc.z();
    const Eigen::Vector3f dm_dpc(gxi * fx * iz, gyi * fy * iz,
                                 -(gxi * fx * pc.x() + gyi * fy * pc.y()) * iz * iz);
    // The image content moves by du: at a fixed pixel the model changes by -grad m . du.
    const Eigen::Vector3f lever = C * (q - piv);
    const Eigen::Vector3f jr = lever.cross(dm_dpc);
    L->M(k, 0) = -dm_dpc.x();
    L->M(k, 1) = -dm_dpc.y();
    L->M(k, 2) = -dm_dpc.z();
    L->M(k, 3) = -jr.x();
    L->M(k, 4) = -jr.y();
    L->M(k, 5) = -jr.z();
  }
  // Normal equations with the photometric parameters marginalised (Schur complement), all
  // from one symmetric product of sqrt(w) [J P r].
  const int p = L->p;
  MatXf Z(n, kDof + p + 1);
  const VecXf sw = L->w.cwiseSqrt();
  Z.leftCols(kDof + p) = sw.asDiagonal() * L->M;
  Z.col(kDof + p) = sw.cwiseProduct(L->r);
  const MatX H = gram(Z);
  const Mat6 A = H.topLeftCorner<kDof, kDof>();
  const MatX Bt = H.block(0, kDof, kDof, p);
  MatX Cm = H.block(kDof, kDof, p, p);
  Cm.diagonal().array() += 1e-9 * std::max(1.0, Cm.diagonal().maxCoeff());
  const Eigen::LDLT<MatX> Cl(Cm);
  L->CinvBt = Cl.solve(Bt.transpose());
  L->A = A - Bt * L->CinvBt;
  L->g = H.col(kDof + p).head<kDof>() - L->CinvBt.transpose() * H.col(kDof + p).segment(kDof, p);
  L->wrr = H(kDof + p, kDof + p);
  L->wsum = static_cast<double>(L->w.sum());
}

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

// How far (the level's pixels) the image of the box's corners moves from pose a to pose b.
double image_motion(const render::CameraIntrinsics& cam, const Eigen::AlignedBox3f& box,
                    const RelativePose& a, const RelativePose& b) {
  double m = 0.0;
  for (int c = 0; c < 8; ++c) {
    const geo::Vec3 q = box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(c)).cast<double>();
    const geo::Vec3 pa = a.s_c + a.C_L_c * q, pb = b.s_c + b.C_L_c * q;
    if (!(pa.z() > 1e-3) || !(pb.z() > 1e-3)) return 1e9;
    m = std::max(m, (cam.project(pa) - cam.project(pb)).norm());
  }
  return m;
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
    if (!have_acc) {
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
  const Linearisation& L = final_lin;
  r.final_score = L.cost;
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

namespace prenav::update {

double robust_sigma(std::vector<double>& abs_values) {
  if (abs_values.empty()) return 0.0;
  const auto mid = abs_values.begin() + static_cast<std::ptrdiff_t>(abs_values.size() / 2);
  std::nth_element(abs_values.begin(), mid, abs_values.end());
  return 1.4826 * *mid;
}

}  // namespace prenav::update
