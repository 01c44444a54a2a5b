// Batch renderer: geometry against projected vertices, batch == single renders bit for bit,
// clipping, and a clear error without EGL.
#include <prenav/geo/units.hpp>
#include <prenav/render/batch_renderer.hpp>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "render/test_support.hpp"
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

using prenav::geo::kPi;

namespace prenav::render {
namespace {

using test::nominal_pose;
using test::scattered_poses;
using test::small_config;

const Mesh& tanker() {
  static const Mesh mesh = load_model(test::asset_sidecar());
  return mesh;
}

// One renderer per configuration for the whole suite: context creation costs ~50 ms.
BatchRenderer& renderer() {
  static BatchRenderer r(small_config(), tanker());
  return r;
}

// Reference silhouette by CPU scan conversion of the projected triangles (OpenCV fillConvexPoly
// with 8 sub-pixel bits, at 4x resolution). It shares nothing with GL but the projection
// formula, so it checks the projection, the pixel-centre convention and the row order.
cv::Mat reference_mask(const Mesh& mesh, const geo::RelativePose& pose, const CameraIntrinsics& cam,
                       int super) {
  cv::Mat mask = cv::Mat::zeros(cam.height * super, cam.width * super, CV_8UC1);
  constexpr int kShift = 8;
  const double scale = super * (1 << kShift);
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    std::array<cv::Point, 3> pts;
    for (int i = 0; i < 3; ++i) {
      const geo::Vec3 p_c =
          pose.C_L_c * mesh.positions_L[mesh.indices[t + i]].cast<double>() + pose.s_c;
      const Eigen::Vector2d uv = cam.project(p_c);
      // pixel (u, v) of the camera covers [u - 0.5, u + 0.5): sub-pixel centre at super*(u+0.5)-0.5
      pts[i] =
          cv::Point(static_cast<int>(std::lround((super * (uv.x() + 0.5) - 0.5) * (1 << kShift))),
                    static_cast<int>(std::lround((super * (uv.y() + 0.5) - 0.5) * (1 << kShift))));
    }
    (void)scale;
    cv::fillConvexPoly(mask, pts.data(), 3, cv::Scalar(255), cv::LINE_8, kShift);
  }
  return mask;
}

struct Silhouette {
  cv::Rect box;
  cv::Point2d centroid;
  double area;
};

Silhouette silhouette(const cv::Mat& image, double pixel_size = 1.0) {
  const cv::Mat lit = image > 0;
  const cv::Moments m = cv::moments(lit, true);
  Silhouette s;
  s.box = cv::boundingRect(lit);
  s.area = m.m00;
  // Centre of a pixel (i, j) of a super-sampled mask is at ((i + 0.5)/super - 0.5) in camera px.
  s.centroid = cv::Point2d((m.m10 / m.m00 + 0.5) * pixel_size - 0.5,
                           (m.m01 / m.m00 + 0.5) * pixel_size - 0.5);
  return s;
}

TEST(BatchRenderer, CreatesAHeadlessContext) {
  const BatchRenderer& r = renderer();
  EXPECT_GE(r.max_tiles(), 64);
  EXPECT_FALSE(r.context().description().empty());
  std::printf("context: %s\n", r.context().description().c_str());
}

Mesh box_mesh(const Eigen::Vector3f& half) {
  Mesh m;
  for (int i = 0; i < 8; ++i) {
    m.positions_L.emplace_back((i & 1 ? 1 : -1) * half.x(), (i & 2 ? 1 : -1) * half.y(),
                               (i & 4 ? 1 : -1) * half.z());
    m.normals_L.push_back(m.positions_L.back().normalized());
    m.temperature.push_back(0.5f);
  }
  m.indices = {0, 1, 3, 0, 3, 2, 4, 6, 7, 4, 7, 5, 0, 4, 5, 0, 5, 1,
               2, 3, 7, 2, 7, 6, 0, 2, 6, 0, 6, 4, 1, 5, 7, 1, 7, 3};
  m.parts.push_back(MeshPart{"box", "box", 0, 36});
  return m;
}

// A convex solid: the silhouette is the convex hull of the projected vertices, so its bounding
// box and centroid follow from the vertices alone. A lit pixel is one whose centre is inside,
// so the lit pixels' outer edges lie within 1 px of the vertices' extremes (up to half a pixel
// of sampling plus the drop of an obtuse hull corner over half a pixel); the centroid of the lit
// pixels differs from the hull's by the edge quantisation, averaging to far below 1 px over ~10^4
// pixels.
TEST(BatchRenderer, ConvexSilhouetteMatchesProjectedVertices) {
  const Mesh box = box_mesh(Eigen::Vector3f(9.0f, 6.0f, 4.0f));
  RendererConfig c = small_config();
  c.max_tiles = 8;
  BatchRenderer r(c, box);
  std::vector<geo::RelativePose> poses;
  for (int k = 0; k < 6; ++k) {
    const Eigen::Vector3d rpy(0.3 + 0.2 * k, -0.4 + 0.15 * k, 0.25 * k);
    poses.push_back(geo::RelativePose{geo::Vec3(-3.0 + k, 2.0 - 0.7 * k, 55.0 + 3 * k),
                                      test::behind_view(rpy)});
  }
  const Atlas& atlas = r.render(poses);
  const CameraIntrinsics cam = c.tile_camera();
  for (int k = 0; k < atlas.tile_count(); ++k) {
    SCOPED_TRACE(k);
    std::vector<cv::Point2f> uv;
    for (const auto& p : box.positions_L) {
      const Eigen::Vector2d q = cam.project(poses[k].C_L_c * p.cast<double>() + poses[k].s_c);
      uv.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()));
    }
    std::vector<cv::Point2f> hull;
    cv::convexHull(uv, hull);
    const cv::Moments hm = cv::moments(hull);
    float x0 = 1e9f, x1 = -1e9f, y0 = 1e9f, y1 = -1e9f;
    for (const auto& q : hull) {
      x0 = std::min(x0, q.x);
      x1 = std::max(x1, q.x);
      y0 = std::min(y0, q.y);
      y1 = std::max(y1, q.y);
    }
    const cv::Rect2f hb(x0, y0, x1 - x0, y1 - y0);
    const Silhouette got = silhouette(atlas.tile(k));
    ASSERT_GT(got.area, 3000.0);
    ASSERT_GT(hb.x, 0.0f);
    ASSERT_LT(hb.x + hb.width, cam.width - 1.0f);
    // lit pixels as areas: pixel i covers [i - 0.5, i + 0.5]
    EXPECT_NEAR(got.box.x - 0.5, hb.x, 1.0);
    EXPECT_NEAR(got.box.br().x - 0.5, hb.x + hb.width, 1.0);
    EXPECT_NEAR(got.box.y - 0.5, hb.y, 1.0);
    EXPECT_NEAR(got.box.br().y - 0.5, hb.y + hb.height, 1.0);
    EXPECT_NEAR(got.centroid.x, hm.m10 / hm.m00, 1.0);
    EXPECT_NEAR(got.centroid.y, hm.m01 / hm.m00, 1.0);
    std::printf("box %d: centroid (%.3f, %.3f) vs hull (%.3f, %.3f)\n", k, got.centroid.x,
                got.centroid.y, hm.m10 / hm.m00, hm.m01 / hm.m00);
  }
}

// The tanker, not convex and with thin edge-on parts (wing tips, fin) that may cover no pixel
// centre near their extremes, so there the box is only bounded: every lit pixel centre lies
// inside the projected vertices' box (no pixel outside the model). Area and centroid agree
// within 1 px with an independent 4x-supersampled CPU scan conversion of the projected triangles.
TEST(BatchRenderer, TankerSilhouetteMatchesProjectedVertices) {
  const auto poses = scattered_poses(4, 7);
  const Atlas& atlas = renderer().render(poses);
  const CameraIntrinsics cam = small_config().tile_camera();
  for (int k = 0; k < atlas.tile_count(); ++k) {
    SCOPED_TRACE(k);
    const Silhouette got = silhouette(atlas.tile(k));
    ASSERT_GT(got.area, 2000.0);
    double u0 = 1e9, u1 = -1e9, v0 = 1e9, v1 = -1e9;
    for (const auto& p : tanker().positions_L) {
      const Eigen::Vector2d uv = cam.project(poses[k].C_L_c * p.cast<double>() + poses[k].s_c);
      u0 = std::min(u0, uv.x());
      u1 = std::max(u1, uv.x());
      v0 = std::min(v0, uv.y());
      v1 = std::max(v1, uv.y());
    }
    ASSERT_GT(u0, 0.0);  // fully in view, so the box is not clipped
    ASSERT_LT(u1, cam.width - 1.0);
    EXPECT_GE(got.box.x, u0 - 1e-3);
    EXPECT_LE(got.box.x + got.box.width - 1, u1 + 1e-3);
    EXPECT_GE(got.box.y, v0 - 1e-3);
    EXPECT_LE(got.box.y + got.box.height - 1, v1 + 1e-3);
    constexpr int kSuper = 4;
    const Silhouette ref =
        silhouette(reference_mask(tanker(), poses[k], cam, kSuper), 1.0 / kSuper);
    EXPECT_NEAR(got.centroid.x, ref.centroid.x, 1.0);
    EXPECT_NEAR(got.centroid.y, ref.centroid.y, 1.0);
    // Area to the edge quantisation: at most ~0.5 px along a perimeter of ~2 box sides.
    EXPECT_NEAR(got.area, ref.area / (kSuper * kSuper), got.box.width + got.box.height);
    std::printf("tile %d: centroid (%.3f, %.3f) vs reference (%.3f, %.3f), area %.0f vs %.0f\n", k,
                got.centroid.x, got.centroid.y, ref.centroid.x, ref.centroid.y, got.area,
                ref.area / (kSuper * kSuper));
  }
}

// The IR model: the exhaust is the hottest thing in the image, the sky is 0.
TEST(BatchRenderer, HotEnginesOnAColdSky) {
  const Atlas& atlas = renderer().render({nominal_pose()});
  double lo = 0, hi = 0;
  cv::minMaxLoc(atlas.tile(0), &lo, &hi);
  EXPECT_EQ(lo, 0.0);
  EXPECT_GE(hi, 0.9 * 255);  // exhaust: T = 1, seen nearly face on
  const cv::Mat lit = atlas.tile(0) > 0;
  const double mean_lit = cv::mean(atlas.tile(0), lit)[0];
  EXPECT_GT(mean_lit, 0.35 * 255);  // airframe warm: T = 0.5..0.55, limb-darkened
  EXPECT_LT(mean_lit, 0.60 * 255);
}

void expect_batch_equals_singles(BatchRenderer& r, int n) {
  const auto poses = scattered_poses(n, 1000 + static_cast<std::uint64_t>(n));
  const cv::Mat batch = r.render(poses).image().clone();
  ASSERT_EQ(batch.rows, n * r.render({poses[0]}).tile_height());
  for (int k = 0; k < n; ++k) {
    SCOPED_TRACE(k);
    const Atlas& single = r.render({poses[static_cast<std::size_t>(k)]});
    const cv::Mat tile = batch.rowRange(k * single.tile_height(), (k + 1) * single.tile_height());
    ASSERT_GT(cv::countNonZero(tile), 500);
    EXPECT_EQ(cv::countNonZero(tile != single.tile(0)), 0);
  }
  // and the tiles differ from one another (the poses do)
  EXPECT_GT(cv::countNonZero(batch.rowRange(0, batch.rows / n) !=
                             batch.rowRange(batch.rows / n, 2 * batch.rows / n)),
            100);
}

TEST(BatchRenderer, TileEqualsSingleRenderBitForBit) {
  expect_batch_equals_singles(renderer(), 13);
}

TEST(BatchRenderer, FullAtlasOf64EqualsSingleRenders) {
  expect_batch_equals_singles(renderer(), 64);
}

TEST(BatchRenderer, SeveralDrawsPerCallEqualSingleRenders) {
  RendererConfig c = small_config(160, 128);
  c.tiles_per_draw = 5;
  c.max_tiles = 16;
  BatchRenderer r(c, tanker());
  expect_batch_equals_singles(r, 13);
}

TEST(BatchRenderer, GeometryShaderPathEqualsSingleRenders) {
  RendererConfig c = small_config(160, 128);
  c.force_geometry_shader = true;
  c.max_tiles = 16;
  BatchRenderer r(c, tanker());
  expect_batch_equals_singles(r, 16);
}

// The shipped asset says closed_outward, so back faces are culled. Were its winding wrong, the
// culled image would lose the faces toward the camera (most of the lit pixels). Right, it
// equals the unculled image except where a back and a front face meet at a silhouette fold
// with equal depth (a few pixels, each within the grazing-angle spread of intensities).
TEST(BatchRenderer, BackFaceCullingOfTheClosedAssetChangesNothingVisible) {
  ASSERT_TRUE(tanker().closed_outward);
  RendererConfig c = small_config();
  c.cull_back_faces = false;
  c.max_tiles = 8;
  BatchRenderer unculled(c, tanker());
  const auto poses = scattered_poses(8, 99);
  const cv::Mat ref = unculled.render(poses).image().clone();
  const cv::Mat got = renderer().render(poses).image();
  const int lit = cv::countNonZero(ref);
  EXPECT_EQ(cv::countNonZero((got > 0) != (ref > 0)), 0);  // the same silhouette
  cv::Mat diff;
  cv::absdiff(got, ref, diff);
  EXPECT_LE(cv::countNonZero(diff), lit / 100);
  std::printf("culled vs unculled: %d of %d lit pixels differ\n", cv::countNonZero(diff), lit);
}

// Geometry outputs (what the direct image update builds its Jacobian and photometric fit
// from): every covered pixel's lead-frame point projects back onto that pixel (within the
// interpolation of a triangle's interior: 0.5 px plus the depth precision), its coverage is
// exactly where the image is lit, each pixel's emission sits in the one channel of its
// vertex group, and the image does not change with the extra outputs.
TEST(BatchRenderer, GeometryOutputsProjectBackAndSplitTheEmissionByGroup) {
  RendererConfig c = small_config();
  c.geometry_outputs = true;
  c.max_tiles = 2;
  BatchRenderer r(c, tanker());
  const geo::RelativePose pose = nominal_pose();
  const Atlas& atlas = r.render({pose, pose});
  ASSERT_TRUE(atlas.has_geometry_outputs());
  const cv::Mat image = atlas.tile(1).clone();
  const cv::Mat surface = atlas.surface(1).clone();
  const cv::Mat groups = atlas.groups(1).clone();
  ASSERT_EQ(surface.type(), CV_32FC4);
  ASSERT_EQ(groups.type(), CV_8UC4);
  // The image of the same pose from a renderer without them.
  const cv::Mat plain = renderer().render({pose}).tile(0).clone();
  EXPECT_EQ(cv::countNonZero(image != plain), 0);
  const CameraIntrinsics cam = c.tile_camera();
  int covered = 0, far = 0;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec4f s = surface.at<cv::Vec4f>(y, x);
      const cv::Vec4b g = groups.at<cv::Vec4b>(y, x);
      const bool lit = image.at<std::uint8_t>(y, x) > 0;
      ASSERT_EQ(s[3] > 0.5f, lit) << x << "," << y;
      int channels = 0, value = 0;
      for (int k = 0; k < 4; ++k) {
        if (g[k] > 0) {
          ++channels;
          value = g[k];
        }
      }
      if (!lit) {
        EXPECT_EQ(channels, 0) << x << "," << y;
        continue;
      }
      ++covered;
      EXPECT_EQ(channels, 1) << x << "," << y;
      EXPECT_EQ(value, image.at<std::uint8_t>(y, x)) << x << "," << y;
      const geo::Vec3 p_c = pose.C_L_c * geo::Vec3(s[0], s[1], s[2]) + pose.s_c;
      const Eigen::Vector2d uv = cam.project(p_c);
      if ((uv - Eigen::Vector2d(x, y)).cwiseAbs().maxCoeff() > 0.75) ++far;
    }
  }
  EXPECT_GT(covered, 1000);
  EXPECT_EQ(far, 0) << "of " << covered << " covered pixels";
  // Each group present in the mesh shows up (airframe, warm engine parts, exhaust, boom).
  std::array<cv::Mat, 4> ch;
  cv::split(groups, ch.data());
  for (int k = 0; k < 4; ++k) EXPECT_GT(cv::countNonZero(ch[static_cast<std::size_t>(k)]), 0) << k;
}

TEST(BatchRenderer, TilesAreViewsIntoTheAtlas) {
  const Atlas& atlas = renderer().render(scattered_poses(3));
  ASSERT_EQ(atlas.tile_count(), 3);
  EXPECT_EQ(atlas.image().rows, 3 * atlas.tile_height());
  EXPECT_EQ(atlas.image().cols, atlas.tile_width());
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(atlas.tile(k).data,
              atlas.image().data + k * atlas.tile_height() * atlas.image().step);
    EXPECT_TRUE(atlas.tile(k).isContinuous());
  }
}

TEST(BatchRenderer, TankerBehindTheCameraGivesAnEmptyTile) {
  geo::RelativePose behind = nominal_pose();
  behind.s_c.z() = -20.0;  // nose 20 m behind the camera, tail 61 m behind
  const Atlas& atlas = renderer().render({nominal_pose(), behind, nominal_pose()});
  EXPECT_EQ(cv::countNonZero(atlas.tile(1)), 0);
  EXPECT_GT(cv::countNonZero(atlas.tile(0)), 2000);
  EXPECT_EQ(cv::countNonZero(atlas.tile(0) != atlas.tile(2)), 0);
}

// Partly out of view: the tile must be the in-view part of what a wider camera (same fx, cx:
// the extra columns lie to the right) sees. The two projections differ in float rounding only,
// so pixels may differ only where a triangle edge crosses a pixel centre: allow 1 % of the lit
// pixels, far below the ~50 % that a wrong (wrapped, mirrored or unclipped) image would give.
TEST(BatchRenderer, PartlyOutOfViewIsClippedNotWrong) {
  geo::RelativePose pose = nominal_pose();
  pose.s_c.x() += 22.0;  // tanker shifted right: its right wing leaves the image
  const RendererConfig narrow_cfg = small_config();
  RendererConfig wide_cfg = narrow_cfg;
  wide_cfg.camera.width = 2 * narrow_cfg.camera.width;
  wide_cfg.max_tiles = 2;
  BatchRenderer wide(wide_cfg, tanker());
  const cv::Mat ref = wide.render({pose}).tile(0).colRange(0, narrow_cfg.camera.width).clone();
  const cv::Mat right_part =
      wide.render({pose}).tile(0).colRange(narrow_cfg.camera.width, wide_cfg.camera.width);
  ASSERT_GT(cv::countNonZero(right_part), 200);  // really partly outside
  const cv::Mat got = renderer().render({pose}).tile(0);
  const int lit = cv::countNonZero(got);
  ASSERT_GT(lit, 2000);
  EXPECT_GT(cv::countNonZero(got.col(got.cols - 1)), 5);  // reaches the edge
  EXPECT_LE(cv::countNonZero(got != ref), lit / 100);
}

// Camera inside the formation, tanker straddling the camera plane (nose behind, tail ahead):
// the near plane clips it; nothing behind the camera may appear, so the image must lie inside
// the CPU reference of the triangles wholly in front of the near plane plus the clipped ones'
// in-front parts. Checked loosely: all lit pixels in the upper half-plane the tail occupies.
TEST(BatchRenderer, StraddlingTheCameraIsClipped) {
  geo::RelativePose pose;
  pose.C_L_c = test::behind_view();
  pose.s_c = geo::Vec3(0.0, -2.5, 10.0);  // nose 10 m ahead, tail 31 m behind, 2.5 m above
  const Atlas& atlas = renderer().render({pose});
  const cv::Mat got = atlas.tile(0);
  const CameraIntrinsics cam = small_config().tile_camera();
  EXPECT_GT(cv::countNonZero(got), 2000);
  // In front of the camera lie only the front 10 m of the fuselage (the wing root starts
  // 13.6 m aft of the nose), all above the camera (y_c <= -2.5 + 1.85 < 0), hence above row
  // cy. A triangle reaching behind the camera but projected without clipping would land
  // below it.
  const int lower_rows = static_cast<int>(std::floor(cam.cy)) + 1;
  EXPECT_EQ(cv::countNonZero(got.rowRange(lower_rows, got.rows)), 0);
}

// A 100k+ triangle mesh (a finely tessellated sphere) loads and renders: its silhouette is the
// circle of radius f tan(asin(r/d)), area within 1 % (edge quantisation ~ sqrt(perimeter) px).
TEST(BatchRenderer, HundredThousandTriangleMesh) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("prenav_render_sphere_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const int n_lat = 200, n_lon = 260;  // 2 * 199 * 260 = 103 480 triangles (poles as fans)
  {
    std::ofstream obj(dir / "sphere.obj");
    obj << "o sphere\n";
    const double r = 5.0;
    for (int i = 1; i < n_lat; ++i) {
      const double th = kPi * i / n_lat;
      for (int j = 0; j < n_lon; ++j) {
        const double ph = 2 * kPi * j / n_lon;
        obj << "v " << r * std::sin(th) * std::cos(ph) << ' ' << r * std::sin(th) * std::sin(ph)
            << ' ' << r * std::cos(th) << '\n';
      }
    }
    obj << "v 0 0 " << r << "\nv 0 0 " << -r << '\n';
    const int top = (n_lat - 1) * n_lon + 1, bottom = top + 1;
    auto id = [&](int i, int j) { return (i - 1) * n_lon + (j % n_lon) + 1; };
    for (int j = 0; j < n_lon; ++j) {
      obj << "f " << top << ' ' << id(1, j) << ' ' << id(1, j + 1) << '\n';
      obj << "f " << bottom << ' ' << id(n_lat - 1, j + 1) << ' ' << id(n_lat - 1, j) << '\n';
    }
    for (int i = 1; i + 1 < n_lat; ++i) {
      for (int j = 0; j < n_lon; ++j) {
        obj << "f " << id(i, j) << ' ' << id(i + 1, j) << ' ' << id(i + 1, j + 1) << '\n';
        obj << "f " << id(i, j) << ' ' << id(i + 1, j + 1) << ' ' << id(i, j + 1) << '\n';
      }
    }
    std::ofstream yaml(dir / "sphere.yaml");
    yaml << "model: sphere.obj\nmetres_per_unit: 1.0\naxes_L: \"x y z\"\norigin_file: [0, 0, 0]\n";
  }
  const Mesh sphere = load_model((dir / "sphere.yaml").string());
  std::filesystem::remove_all(dir);
  ASSERT_GE(sphere.triangle_count(), 100000u);
  RendererConfig c = small_config();
  c.camera.cx = 159.5;
  c.camera.cy = 127.5;
  c.max_tiles = 2;
  BatchRenderer r(c, sphere);
  const double d = 30.0;
  const Atlas& atlas = r.render({geo::RelativePose{geo::Vec3(0, 0, d), geo::Mat3::Identity()}});
  const Silhouette s = silhouette(atlas.tile(0));
  const double radius_px = c.camera.fx * std::tan(std::asin(5.0 / d));
  EXPECT_NEAR(s.area, kPi * radius_px * radius_px, 0.01 * kPi * radius_px * radius_px);
  EXPECT_NEAR(s.centroid.x, 159.5, 0.1);
  EXPECT_NEAR(s.centroid.y, 127.5, 0.1);
}

TEST(BatchRenderer, DownscaledTilesMatchTheScaledCamera) {
  RendererConfig c = small_config(640, 512);
  c.downscale = 2;
  c.max_tiles = 2;
  BatchRenderer r(c, tanker());
  const Atlas& atlas = r.render({nominal_pose()});
  EXPECT_EQ(atlas.tile_width(), 320);
  EXPECT_EQ(atlas.tile_height(), 256);
  // pixel centres: u' = (u + 0.5) / 2 - 0.5
  const CameraIntrinsics half = c.tile_camera();
  EXPECT_DOUBLE_EQ(half.fx, 175.0);
  EXPECT_DOUBLE_EQ(half.cx, (c.camera.cx + 0.5) / 2 - 0.5);
  // and the tiles are exactly those of a full-resolution renderer of the downscaled camera
  RendererConfig direct = c;
  direct.camera = half;
  direct.downscale = 1;
  BatchRenderer r2(direct, tanker());
  EXPECT_GT(cv::countNonZero(atlas.tile(0)), 500);
  EXPECT_EQ(cv::countNonZero(atlas.tile(0) != r2.render({nominal_pose()}).tile(0)), 0);
}

// The third-party FlightGear KC-135 (AC3D, not declared closed: drawn without culling) renders
// with the silhouette centroid of the CPU scan conversion of its projected triangles.
TEST(BatchRenderer, RendersTheFlightGearModel) {
  const std::filesystem::path ac =
      std::filesystem::path(PRENAV_SHARED_DIR) / "models" / "flightgear-kc135" / "KC135.ac";
  if (!std::filesystem::exists(ac)) GTEST_SKIP() << "third-party model absent: " << ac.string();
  const std::filesystem::path sidecar = std::filesystem::temp_directory_path() /
                                        ("prenav_kc135_" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(sidecar) << "model: " << ac.string()
                         << "\nmetres_per_unit: 1.0\naxes_L: \"-x -z -y\"\n"
                            "origin_rule: forward_most_vertex\n";
  const Mesh fg = load_model(sidecar.string());
  std::filesystem::remove(sidecar);
  ASSERT_FALSE(fg.closed_outward);
  RendererConfig c = small_config();
  c.max_tiles = 2;
  BatchRenderer r(c, fg);
  geo::RelativePose pose = nominal_pose();
  pose.s_c.z() += 8.0;  // a little larger model: keep it in view
  const Silhouette got = silhouette(r.render({pose}).tile(0));
  constexpr int kSuper = 4;
  const Silhouette ref =
      silhouette(reference_mask(fg, pose, c.tile_camera(), kSuper), 1.0 / kSuper);
  ASSERT_GT(got.area, 2000.0);
  EXPECT_NEAR(got.centroid.x, ref.centroid.x, 1.0);
  EXPECT_NEAR(got.centroid.y, ref.centroid.y, 1.0);
  std::printf("FlightGear KC-135: %zu triangles, centroid (%.2f, %.2f) vs (%.2f, %.2f)\n",
              fg.triangle_count(), got.centroid.x, got.centroid.y, ref.centroid.x, ref.centroid.y);
}

// Shader lookup order (io::shader_dirs): the explicit folder, $PRENAV_SHADER_DIR, beside the
// binary holding the library (an installed prefix), the install folder, the build tree; folders
// that do not exist are left out but for the first two, and a folder without the shaders is
// passed over.
TEST(BatchRenderer, ShaderSearchOrder) {
  ::setenv("PRENAV_SHADER_DIR", "/env/shaders", 1);
  const auto paths = shader_search_paths("/explicit/shaders");
  ::unsetenv("PRENAV_SHADER_DIR");
  ASSERT_GE(paths.size(), 3u);
  EXPECT_EQ(paths[0], "/explicit/shaders");
  EXPECT_EQ(paths[1], "/env/shaders");
  for (std::size_t k = 2; k < paths.size(); ++k) {
    EXPECT_TRUE(std::filesystem::is_directory(paths[k])) << paths[k];
  }
  // The build tree's copy is found (beside the library in build/src, or as the last resort).
  const std::string build_copy =
      std::filesystem::weakly_canonical(std::string(PRENAV_BINARY_DIR) + "/share/prenav/shaders");
  EXPECT_NE(std::find(paths.begin(), paths.end(), build_copy), paths.end());
  EXPECT_EQ(shader_search_paths("").size(), paths.size() - 2);  // neither explicit nor env
  RendererConfig c = small_config(64, 48);
  c.shader_dir = "/nonexistent/shaders";  // passed over: the build tree's copy is found
  c.max_tiles = 1;
  EXPECT_NO_THROW(BatchRenderer(c, tanker()));
}

TEST(BatchRenderer, RejectsTooManyPoses) {
  std::vector<geo::RelativePose> poses(static_cast<std::size_t>(renderer().max_tiles()) + 1);
  EXPECT_THROW(renderer().render(poses), std::invalid_argument);
  EXPECT_THROW(renderer().render({}), std::invalid_argument);
}

// ---- EGL made unavailable ----------------------------------------------------------------
// The parent runs this very binary again with glvnd pointed at a vendor file that does not
// exist (set before the first EGL call) and reads the child's report.
TEST(EglUnavailableChild, ReportsTheFailingCall) {
  if (std::getenv("PRENAV_RENDER_EGL_CHILD") == nullptr) {
    GTEST_SKIP() << "helper run only by EglUnavailable.FailsWithAClearError";
  }
  try {
    BatchRenderer r(small_config(), tanker());
    std::printf("CHILD-NO-ERROR %s\n", r.context().description().c_str());
  } catch (const EglError& e) {
    std::printf("CHILD-EGL-ERROR call=[%s] code=0x%04X what=[%s]\n", e.call().c_str(),
                e.egl_error(), e.what());
  } catch (const std::exception& e) {
    std::printf("CHILD-OTHER-ERROR %s\n", e.what());
  }
}

TEST(EglUnavailable, FailsWithAClearError) {
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  const std::string cmd =
      "PRENAV_RENDER_EGL_CHILD=1 __EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent.json "
      "__EGL_VENDOR_LIBRARY_DIRS=/nonexistent '" +
      self + "' --gtest_filter=EglUnavailableChild.* 2>&1";
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(cmd.c_str(), "r"), pclose);
  ASSERT_TRUE(pipe);
  std::string out;
  std::array<char, 512> buf{};
  while (std::fgets(buf.data(), buf.size(), pipe.get()) != nullptr) out += buf.data();
  SCOPED_TRACE(out);
  ASSERT_NE(out.find("CHILD-EGL-ERROR"), std::string::npos);  // an EglError, no crash
  EXPECT_NE(out.find("call=[egl"), std::string::npos);        // names the EGL call
  EXPECT_NE(out.find("EGL error 0x"), std::string::npos);     // and its code
  EXPECT_EQ(out.find("code=0x3000"), std::string::npos);      // a real error, not EGL_SUCCESS
}

}  // namespace
}  // namespace prenav::render
