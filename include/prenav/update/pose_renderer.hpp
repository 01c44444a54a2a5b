#pragma once
// What the image update needs from a renderer: draw a batch of relative poses, one tile each.
// The searches use this interface, so they can be tested with a synthetic renderer and run on
// render::BatchRenderer (BatchPoseRenderer below) in the filter.
#include <prenav/geo/relative_pose.hpp>
#include <prenav/render/camera.hpp>

#include <opencv2/core.hpp>

#include <memory>
#include <optional>
#include <vector>

namespace prenav::render {
class BatchRenderer;
struct Mesh;
struct RendererConfig;
}  // namespace prenav::render

namespace prenav::update {

/// One pose's render with the renderer's geometry outputs (render::Atlas::surface, groups):
/// what the direct search's photometric fit and one-render Jacobian need. Views, valid until
/// the next call.
struct GeometryTile {
  cv::Mat image;        // CV_8UC1, the render
  cv::Mat surface;      // CV_32FC4: lead-frame point (m) and 1 where the model covers the pixel
  cv::Mat groups;       // CV_8UC4: the emission of each temperature group
  double draw_s = 0.0;  // wall time of the draw and of the readback (render::Atlas's)
  double readback_s = 0.0;
};

class PoseRenderer {
 public:
  virtual ~PoseRenderer() = default;
  /// One tile per pose (views, valid until the next call); 1 <= poses.size() <= max_tiles().
  virtual std::vector<cv::Mat> render(const std::vector<geo::RelativePose>& poses) = 0;
  virtual int max_tiles() const = 0;
  /// The size of a tile.
  virtual cv::Size tile_size() const = 0;
  /// The tile's resolution divisor relative to the camera frame (1 = full resolution).
  virtual int downscale() const = 0;
  /// The intrinsics of a tile (the camera at 1/downscale() resolution).
  virtual render::CameraIntrinsics tile_camera() const = 0;
  /// Whether render_geometry() works (a renderer built with geometry outputs).
  virtual bool has_geometry() const { return false; }
  /// One pose with its geometry outputs; std::logic_error when !has_geometry().
  virtual GeometryTile render_geometry(const geo::RelativePose& pose);
  /// The rotation pivot its model brings (render::Mesh::rotation_pivot_L_m), if it has one:
  /// ImageUpdater's default.
  virtual std::optional<geo::Vec3> model_rotation_pivot_L_m() const { return std::nullopt; }
  /// The wing span its model brings (render::wing_span_L_m: root, tip, aftmost x), if it has
  /// a wing: the direct search's wing-bend parameter (DirectConfig::wing_bend).
  virtual std::optional<geo::Vec3> model_wing_span_L_m() const { return std::nullopt; }
};

/// render::BatchRenderer behind the PoseRenderer interface (no ownership).
class BatchPoseRenderer : public PoseRenderer {
 public:
  explicit BatchPoseRenderer(render::BatchRenderer& renderer);
  std::vector<cv::Mat> render(const std::vector<geo::RelativePose>& poses) override;
  int max_tiles() const override;
  cv::Size tile_size() const override;
  int downscale() const override;
  render::CameraIntrinsics tile_camera() const override;
  bool has_geometry() const override;
  GeometryTile render_geometry(const geo::RelativePose& pose) override;
  std::optional<geo::Vec3> model_rotation_pivot_L_m() const override;
  std::optional<geo::Vec3> model_wing_span_L_m() const override;

 private:
  render::BatchRenderer& renderer_;
};

/// Batch renderers of one model at several resolutions (a coarse-to-fine pyramid), owned.
class RendererPyramid {
 public:
  /// One BatchRenderer per downscale factor (each config.downscale replaced by the factor;
  /// config.geometry_outputs as given, see UpdateConfig::needs_geometry()).
  RendererPyramid(const render::RendererConfig& config, const render::Mesh& mesh,
                  const std::vector<int>& downscales);
  ~RendererPyramid();
  RendererPyramid(const RendererPyramid&) = delete;
  RendererPyramid& operator=(const RendererPyramid&) = delete;

  /// The renderers, for ImageUpdater.
  std::vector<PoseRenderer*> levels() const;

 private:
  std::vector<std::unique_ptr<render::BatchRenderer>> renderers_;
  std::vector<std::unique_ptr<BatchPoseRenderer>> adapters_;
};

}  // namespace prenav::update
