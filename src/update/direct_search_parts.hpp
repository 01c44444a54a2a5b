#pragma once
// The direct search's parts (private to src/update), shared by its files:
//   direct_linearisation.cpp  one render's linearisation: the photometric fit, robust weights,
//                             the pose Jacobian and the normal equations
//   direct_roi.cpp            the compared region (ROI) of a level and the model's image motion
//   direct_parts.cpp          the part separation of the final fit (fault detection and
//                             exclusion over the airframe's parts)
//   direct_search.cpp         the search over the levels, R and the final checks
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "search.hpp"
#include <array>
#include <cstdint>
#include <vector>

namespace prenav::update::detail {

using MatX = Eigen::MatrixXd;
using VecXf = Eigen::VectorXf;
using VecX = Eigen::VectorXd;
using Loss = DirectConfig::Loss;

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

// The airframe's parts of the part separation (DirectConfig::part_separation), by the
// lead-frame point a pixel sees: kNoPart for a pixel without pose information (no surface
// within the blur's reach, or no model gradient).
constexpr std::uint8_t kNoPart = 0;
constexpr int kParts = 4;  // 1 fore fuselage, 2 aft fuselage and fin, 3 left, 4 right
inline std::uint8_t part_of(const Eigen::Vector3f& q_L, float pivot_x_L, float root_m) {
  if (q_L.y() < -root_m) return 3;
  if (q_L.y() > root_m) return 4;
  return q_L.x() > pivot_x_L ? 1 : 2;
}

// Everything one pose's render gives the search (one linearisation), over the ROI's pixels.
struct Linearisation {
  int p = 0;          // photometric parameters (with the wing's bend, last, when fitted)
  bool bend = false;  // the last of them is the wing's bend (DirectConfig::wing_bend)
  MatXf M;            // n x (6 + p): the pose Jacobian (pivot coordinates), the basis
  VecXf f;            // the blurred frame
  VecX theta;         // the fitted photometric parameters
  VecXf r;            // residual m - f
  VecXf w;            // robust weights (times the pixels' multiplicity)
  VecXf valid;        // multiplicity, or 0 near an articulated part
  VecXf gx, gy;       // model gradient (levels per pixel)
  std::vector<std::uint8_t> part;  // per pixel, part_of() or kNoPart
  // Per part (index part_of()), C_L_c (centroid - pivot): the lever of a rotation of the part
  // about its own centroid, camera axes (m).
  std::array<Eigen::Vector3d, kParts + 1> part_lever_c{};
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

// ---- the ROI and the image motion (direct_roi.cpp) ----------------------------------------

Coverage coverage_of(const cv::Mat& surface);
Roi make_roi(const cv::Mat& image, const Coverage& coverage, int margin_px, int reach_px,
             double sigma);
VecXf carry_weights(const Roi& from, const VecXf& w_from, const Roi& to, cv::Size tile);
double image_motion(const render::CameraIntrinsics& cam, const Eigen::AlignedBox3f& box,
                    const RelativePose& a, const RelativePose& b);

// ---- the linearisation (direct_linearisation.cpp) -----------------------------------------

double scale_of(const Linearisation& L, const DirectConfig& dc);
double cost_of(const Linearisation& L, Loss loss, double scale, const DirectConfig& dc);
void linearise(const Context& ctx, const PoseRenderer& renderer, const RelativePose& x,
               const GeometryTile& gt, const Coverage& coverage, const cv::Mat& frame_blur,
               const Roi& roi, double sigma, Loss loss, double fixed_scale, const VecXf* w0,
               Linearisation* L);
/// L's normal equations (A, g, CinvBt, wrr, wsum) from its M, r and w: after linearise(), and
/// again when weights change (a part excluded).
void normal_equations(Linearisation* L);
/// Z^T Z of a tall, narrow float matrix, as doubles (cache-blocked).
MatX gram(const MatXf& Z);

// ---- the part separation (direct_parts.cpp) -----------------------------------------------

struct PartSeparation {
  int tested = 0;                  // parts with enough pixels whose sub-fit constrains every axis
  double statistic = 0;            // the largest delta^T C^-1 delta among them (chi2, 6 dof)
  int worst = -1;                  // its part (0-based: part_of() - 1)
  int excluded = -1;               // the part the measurement leaves out (0-based), -1 none
  bool disagree = false;           // a part disagrees and excluding one does not resolve it
  std::array<double, kParts> q{};  // each part's statistic (NaN: not tested)
};
/// The chi2(6) quantile at 1 - p.
double chi2_6_quantile(double p);
/// Test L's parts (k_sigma2 = k sigma_r^2, R's scale); on exclusion, L's weights of that part
/// are zeroed and its normal equations rebuilt.
PartSeparation separate_parts(Linearisation* L, double k_sigma2, const DirectConfig& dc);

}  // namespace prenav::update::detail
