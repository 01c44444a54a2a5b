// The part separation of the direct search's final fit (DirectConfig::part_separation; issue 20
// s.2): fault detection and exclusion over the airframe's parts, as receiver autonomous
// integrity monitoring does it over satellites by solution separation (Brown 1996; Blanch et
// al. 2015 for ARAIM).
//
// At the converged pose the fit is linear in the change theta = [pose; photometric]: pixel i
// contributes w_i (r_i + M_i theta)^2, so the fit on any set S of pixels is
//   theta_S = -H_S^-1 b_S,   H_S = sum_S w M^T M,   b_S = sum_S w M^T r,
// and with N_j = sum over part j of w [M r]^T [M r] every set's normal equations are sums of
// the N_j (one pass over the pixels serves every subset). The separation of the fit without
// part j from the fit on the set, delta_j = theta_-j - theta (pose rows), has under no fault
// the covariance
//   C_j = k sigma_r^2 (H_-j^-1 - H^-1)_pose                       (nested least squares)
//       + sum_l E_jl S E_jl^T                                      (the parts' placement)
// with E_jl = ([l != j] H_-j^-1 - H^-1) D_l (pose rows) and D_l = sum over part l of w M^T M_l:
// the fit's response to part l moved rigidly by [t; w] (translation, rotation about the
// part's centroid c), S = diag(sigma_m^2 I, sigma_rad^2 I) the budget. A pixel of the part
// changes by M_t t + M_r w + M_t (a x w), a = C_L_c (c - pivot): the rotation columns M_r turn
// about the pivot, and turning about c is that plus the translation w x (pivot - c). So
// M_l = [M_t, M_r + M_t [a x]]. q_j = delta_j^T C_j^-1 delta_j is then chi2(6).
//
// The sub-fits are first order about the full fit's pose (one Gauss-Newton step on the subset):
// exact for the test, whose statistic is the linearised one; for an excluded part the
// measurement is that step, good while it is small against the basin (centimetres against the
// pixel-scale linearisation).
#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include "direct_search_parts.hpp"
#include <cmath>
#include <limits>

namespace prenav::update::detail {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// A sub-fit whose pose variance is this many times the set's on some axis no longer constrains
// that axis: its separation is not tested.
constexpr double kMaxVarianceRatio = 1e4;

struct Fit {
  bool ok = false;
  MatX Hinv;  // m x m
  VecX theta;
};

// The fit of the summed normal equations N ((m + 1) x (m + 1), the residual's last).
Fit fit_of(const MatX& N, int m) {
  Fit f;
  MatX H = N.topLeftCorner(m, m);
  // The ridge normal_equations() puts on the photometric block: a temperature group seen only
  // on the part left out has an empty column here.
  H.diagonal().tail(m - kDof).array() +=
      1e-9 * std::max(1.0, H.diagonal().tail(m - kDof).maxCoeff());
  const Eigen::LDLT<MatX> ldlt(H);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0.0)) return f;
  f.Hinv = ldlt.solve(MatX::Identity(m, m));
  f.theta = -f.Hinv * N.col(m).head(m);
  f.ok = f.Hinv.allFinite() && f.theta.allFinite();
  return f;
}

// q of part j against the set `set` (bit l: part l included; kNoPart always is); NaN when
// it cannot be tested.
double separation(const std::array<MatX, kParts + 1>& N,
                  const std::array<Eigen::Vector3d, kParts + 1>& lever, unsigned set, int j, int m,
                  double k_sigma2, const DirectConfig& dc) {
  MatX Ns = N[kNoPart];
  for (int l = 1; l <= kParts; ++l) {
    if ((set >> l) & 1U) Ns += N[static_cast<std::size_t>(l)];
  }
  const Fit F = fit_of(Ns, m);
  const Fit G = fit_of(Ns - N[static_cast<std::size_t>(j)], m);
  if (!F.ok || !G.ok) return kNaN;
  const Mat6 PF = F.Hinv.topLeftCorner<kDof, kDof>();
  const Mat6 PG = G.Hinv.topLeftCorner<kDof, kDof>();
  if (!((PG.diagonal().array() < kMaxVarianceRatio * PF.diagonal().array()).all())) return kNaN;
  const Vec6 d = G.theta.head<kDof>() - F.theta.head<kDof>();
  Mat6 C = k_sigma2 * (PG - PF);
  Vec6 S;
  S.head<3>().setConstant(dc.part_sigma_m * dc.part_sigma_m);
  const double s_rad = dc.part_sigma_deg * 3.14159265358979323846 / 180.0;
  S.tail<3>().setConstant(s_rad * s_rad);
  for (int l = 1; l <= kParts; ++l) {
    if (((set >> l) & 1U) == 0U) continue;
    const auto lu = static_cast<std::size_t>(l);
    const MatX Nt = N[lu].topLeftCorner(m, 3);
    const Eigen::Vector3d& a = lever[lu];
    Eigen::Matrix3d ax;
    ax << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
    MatX D(m, kDof);
    D.leftCols(3) = Nt;
    D.rightCols(3) = N[lu].block(0, 3, m, 3) + Nt * ax;
    Mat6 E = -F.Hinv.topRows<kDof>() * D;
    if (l != j) E += G.Hinv.topRows<kDof>() * D;
    C.noalias() += E * S.asDiagonal() * E.transpose();
  }
  C.diagonal().head<3>().array() += dc.part_floor_m * dc.part_floor_m;
  const double f_rad = dc.part_floor_deg * 3.14159265358979323846 / 180.0;
  C.diagonal().tail<3>().array() += f_rad * f_rad;
  C = 0.5 * (C + C.transpose()).eval();
  const Eigen::LDLT<Mat6> Cl(C);
  if (Cl.info() != Eigen::Success || !(Cl.vectorD().minCoeff() > 0.0)) return kNaN;
  const double q = d.dot(Cl.solve(d));
  return std::isfinite(q) ? q : kNaN;
}

}  // namespace

double chi2_6_quantile(double p) {
  // P(chi2_6 > x) = exp(-x/2) (1 + x/2 + x^2/8), decreasing in x: bisection.
  const auto tail = [](double x) { return std::exp(-0.5 * x) * (1.0 + 0.5 * x + 0.125 * x * x); };
  double lo = 0.0, hi = 2000.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (tail(mid) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

PartSeparation separate_parts(Linearisation* L, double k_sigma2, const DirectConfig& dc) {
  PartSeparation out;
  out.q.fill(kNaN);
  const int m = kDof + L->p;
  const auto n = L->r.size();
  std::array<int, kParts + 1> rows{};
  std::array<int, kParts + 1> informative{};
  for (Eigen::Index i = 0; i < n; ++i) {
    const int j = L->part[static_cast<std::size_t>(i)];
    ++rows[static_cast<std::size_t>(j)];
    if (L->w(i) > 0.0f && L->M.row(i).head<kDof>().squaredNorm() > 0.0f) {
      ++informative[static_cast<std::size_t>(j)];
    }
  }
  std::array<MatXf, kParts + 1> Z;
  for (int j = 0; j <= kParts; ++j) Z[static_cast<std::size_t>(j)].resize(rows[j], m + 1);
  std::array<int, kParts + 1> at{};
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto j = static_cast<std::size_t>(L->part[static_cast<std::size_t>(i)]);
    const float sw = std::sqrt(L->w(i));
    auto z = Z[j].row(at[j]++);
    z.head(m) = sw * L->M.row(i);
    z(m) = sw * L->r(i);
  }
  std::array<MatX, kParts + 1> N;
  for (std::size_t j = 0; j <= kParts; ++j) {
    N[j] = Z[j].rows() > 0 ? gram(Z[j]) : MatX::Zero(m + 1, m + 1);
  }
  const double threshold = chi2_6_quantile(dc.part_false_alarm);
  unsigned all = 0;
  for (int l = 1; l <= kParts; ++l) all |= 1U << l;
  for (int j = 1; j <= kParts; ++j) {
    if (informative[static_cast<std::size_t>(j)] < dc.min_part_px) continue;
    const double q = separation(N, L->part_lever_c, all, j, m, k_sigma2, dc);
    if (!std::isfinite(q)) continue;
    out.q[static_cast<std::size_t>(j - 1)] = q;
    ++out.tested;
    if (out.worst < 0 || q > out.statistic) {
      out.statistic = q;
      out.worst = j - 1;
    }
  }
  if (out.tested == 0 || out.statistic <= threshold) return out;
  // The worst part left out: the rest must agree among themselves.
  const int worst = out.worst + 1;
  const unsigned rest = all & ~(1U << worst);
  for (int k = 1; k <= kParts; ++k) {
    if (k == worst || informative[static_cast<std::size_t>(k)] < dc.min_part_px) continue;
    const double q = separation(N, L->part_lever_c, rest, k, m, k_sigma2, dc);
    if (std::isfinite(q) && q > threshold) {
      out.disagree = true;
      return out;
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (L->part[static_cast<std::size_t>(i)] == worst) L->w(i) = 0.0f;
  }
  normal_equations(L);
  out.excluded = out.worst;
  return out;
}

}  // namespace prenav::update::detail
