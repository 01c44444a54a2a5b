#pragma once
// The direct search's parts (private to src/update), shared by its files:
//   direct_linearisation.cpp  one render's linearisation: the photometric fit, robust weights,
//                             the pose Jacobian and the normal equations
//   direct_roi.cpp            the compared region (ROI) of a level and the model's image motion
//   direct_search.cpp         the search over the levels, R and the final checks
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "search.hpp"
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

}  // namespace prenav::update::detail
