// The direct search's linearisation at one pose (direct_search.cpp runs the search).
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
#include <prenav/render/model.hpp>
#include <prenav/update/robust_scale.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "direct_search_parts.hpp"
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

namespace prenav::update::detail {

namespace {

constexpr int kMaxGroups = 4;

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

}  // namespace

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

namespace {

// theta and the residual: the weighted least-squares solve of the photometric parameters (the
// last L->p columns of M) at L's weights.
void solve_photometric(Linearisation* L) {
  const auto n = static_cast<Eigen::Index>(L->f.size());
  const int p = L->p;
  MatXf Z(n, p + 1);
  const VecXf sw = L->w.cwiseSqrt();
  Z.leftCols(p) = sw.asDiagonal() * L->M.rightCols(p);
  Z.col(p) = sw.cwiseProduct(L->f);
  const MatX H = gram(Z);
  MatX C = H.topLeftCorner(p, p);
  C.diagonal().array() += 1e-9 * std::max(1.0, C.diagonal().maxCoeff());
  L->theta = C.ldlt().solve(H.col(p).head(p));
  L->r = L->M.rightCols(p) * L->theta.cast<float>() - L->f;
}

// The robust weights of L's residuals at its scale (times the pixels' validity).
void reweight(Linearisation* L, Loss loss, const DirectConfig& dc) {
  for (Eigen::Index i = 0; i < L->r.size(); ++i) {
    L->w(i) = L->valid(i) * static_cast<float>(loss_weight(loss, L->r(i) / L->scale, dc));
  }
}

// The photometric fit at fixed geometry, `passes` of IRLS from the weights in L->w: theta,
// the model over the rect, r, gradient, scale, weights.
void fit_photometric(Linearisation* L, const Roi& roi, const std::vector<cv::Mat>& basis, Loss loss,
                     double fixed_scale, int passes, const DirectConfig& dc) {
  const int p = L->p;
  cv::Mat gx, gy;
  for (int pass = 0; pass < passes; ++pass) {
    solve_photometric(L);
    // The model over the rect and its gradient (Scharr, levels per pixel).
    L->model = cv::Mat::zeros(roi.rect.size(), CV_32F);
    for (int k = 0; k < p; ++k)
      cv::scaleAdd(basis[static_cast<std::size_t>(k)], L->theta(k), L->model, L->model);
    cv::Scharr(L->model, gx, CV_32F, 1, 0, 1.0 / 32.0, 0.0, cv::BORDER_REPLICATE);
    cv::Scharr(L->model, gy, CV_32F, 0, 1, 1.0 / 32.0, 0.0, cv::BORDER_REPLICATE);
    gather(gx, roi, L->gx.data());
    gather(gy, roi, L->gy.data());
    L->scale = fixed_scale > 0.0 ? fixed_scale : scale_of(*L, dc);
    reweight(L, loss, dc);
  }
  L->cost = cost_of(*L, loss, L->scale, dc);
}

}  // namespace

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
  const float root = static_cast<float>(dc.part_root_m);
  L->M.leftCols<kDof>().setZero();
  L->part.assign(static_cast<std::size_t>(n), kNoPart);
  std::array<Eigen::Vector3d, kParts + 1> q_sum{};
  std::array<int, kParts + 1> q_count{};
  // The wing's bend (DirectConfig::wing_bend): its column, the translation's along the bend.
  const std::optional<geo::Vec3> span =
      dc.wing_bend ? renderer.model_wing_span_L_m() : std::optional<geo::Vec3>{};
  VecXf bend;
  if (span) bend = VecXf::Zero(n);
  const float b_root = span ? static_cast<float>((*span)(0)) : 0.0f;
  const float b_len = span ? static_cast<float>((*span)(1) - (*span)(0)) : 1.0f;
  const float b_aft = span ? static_cast<float>((*span)(2)) : 0.0f;
  const Eigen::Vector3f up_c = -C.col(2);  // -z_L in camera axes
  for (Eigen::Index k = 0; k < n; ++k) {
    const auto u = static_cast<std::size_t>(k);
    const int ey = roi.ys[u] + in_ext.y, ex = roi.xs[u] + in_ext.x;
    const cv::Vec4f& qb = sb.ptr<cv::Vec4f>(ey)[ex];
    const float cbv = qb[3];
    if (!(cbv > 1e-3f)) continue;
    const float ic = 1.0f / cbv;
    const Eigen::Vector3f q(qb[0] * ic, qb[1] * ic, qb[2] * ic);
    // Every pixel near the surface belongs to a part, also those that carry only the
    // photometric parameters (a part left out takes its interior with it).
    L->part[u] = part_of(q, piv.x(), root);
    q_sum[L->part[u]] += q.cast<double>();
    ++q_count[L->part[u]];
    if (L->w(k) == 0.0f) continue;
    const float gxi = L->gx(k), gyi = L->gy(k);
    if (gxi == 0.0f && gyi == 0.0f) continue;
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
    if (span && q.x() >= b_aft) {
      const float s = (std::abs(q.y()) - b_root) / b_len;
      if (s > 0.0f) bend(k) = -dm_dpc.dot(std::min(s, 1.0f) * std::min(s, 1.0f) * up_c);
    }
  }
  const bool add_bend = span && bend.squaredNorm() > 0.0f;
  if (add_bend) {
    const int p0 = L->p;
    L->M.conservativeResize(Eigen::NoChange, kDof + p0 + 1);
    L->M.col(kDof + p0) = bend;
    L->p = p0 + 1;
    L->bend = true;
  }
  if (dc.exclude_part > 0) {
    // A part the part separation excluded (direct_parts.cpp): its pixels leave the fit and
    // its cost.
    for (Eigen::Index k = 0; k < n; ++k) {
      if (L->part[static_cast<std::size_t>(k)] == dc.exclude_part) {
        L->w(k) = 0.0f;
        L->valid(k) = 0.0f;
      }
    }
  }
  if (add_bend || dc.exclude_part > 0) {
    // The bend joins the photometric parameters: theta, the residual, the robust weights and
    // the cost again with it (two passes of the reweighting from the weights the photometric
    // fit ended on, so the weights are those of the whole model's residuals).
    solve_photometric(L);
    if (loss != Loss::kLeastSquares) {
      reweight(L, loss, dc);
      solve_photometric(L);
    }
    L->cost = cost_of(*L, loss, L->scale, dc);
  }
  for (std::size_t j = 0; j <= kParts; ++j) {
    L->part_lever_c[j] = q_count[j] > 0
                             ? Eigen::Vector3d(x.C_L_c * (q_sum[j] / q_count[j] - ctx.pivot.p_L))
                             : Eigen::Vector3d::Zero();
  }
  normal_equations(L);
}

// Normal equations with the photometric parameters marginalised (Schur complement), all from
// one symmetric product of sqrt(w) [J P r].
void normal_equations(Linearisation* L) {
  const auto n = L->r.size();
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

}  // namespace prenav::update::detail

namespace prenav::update {

double robust_sigma(std::vector<double>& abs_values) {
  if (abs_values.empty()) return 0.0;
  const auto mid = abs_values.begin() + static_cast<std::ptrdiff_t>(abs_values.size() / 2);
  std::nth_element(abs_values.begin(), mid, abs_values.end());
  return 1.4826 * *mid;
}

}  // namespace prenav::update
