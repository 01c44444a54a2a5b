#pragma once
// Batch predictive renderer: one call draws N poses of the lead model into one single-channel
// 8-bit atlas, one tile per pose, headless (EGL + an FBO, see egl_context.hpp).
//
// Layout: tile k is rows [k h, (k+1) h) of the atlas, so Atlas::tile(k) is a contiguous
// cv::Mat view (no copy); row 0 of a tile is the top of the image (v = 0), column 0 its left.
// Internally tile k is layer k of a 2D texture array: every tile is rasterised with the very
// same viewport and projection, so tile k is bit for bit a single render of pose k. All tiles
// are drawn by one instanced draw call (gl_InstanceID picks the pose and the layer; the vertex
// shader writes gl_Layer where ARB_shader_viewport_layer_array allows, else a pass-through
// geometry shader does) and read back by one transfer into a persistently mapped pixel buffer
// object. Back faces are culled when the mesh is declared closed (Mesh::closed_outward).
//
// Long-wave IR shading (mimicking the thesis's flight images, figure 2.5: a bright airframe
// and hotter engines on a dark sky). Each vertex carries an emission "temperature" T in 0..1
// from the model sidecar (engines and exhaust hot, airframe warm; see model.hpp). A pixel of
// the model gets
//     I = 255 * T * (1 - k_grazing * (1 - |cos theta|)^2),   k_grazing = 0.35 by default,
// evaluated per vertex and interpolated across each triangle (one varying keeps the software
// rasteriser fast; emission varies slowly over the airframe), with theta the angle between
// the surface normal and the line of sight: painted metal's emissivity
// falls toward grazing angles, which gives the airframe its mild limb darkening and keeps
// silhouette edges visible against one another. The sky is cold: background 0. No lighting,
// no noise: sensor effects belong to the image-update stage.
//
// Depth: a 32-bit float depth buffer with reversed Z (GL 4.5 clip control), precise to well
// under a millimetre from 3 to 300 m; standard Z on a 3.3 context (still < 1 cm at 300 m).
#include <prenav/geo/relative_pose.hpp>
#include <prenav/render/camera.hpp>
#include <prenav/render/egl_context.hpp>
#include <prenav/render/model.hpp>

#include <opencv2/core.hpp>

#include <memory>
#include <string>
#include <vector>

namespace prenav::io {
class ConfigNode;
}

namespace prenav::render {

/// What a configuration may ask of the renderer, checked when it is read (file:line: key), so
/// that a size it cannot draw is refused before any run instead of failing in it. The first
/// two are the least every OpenGL 4.5 implementation supports (llvmpipe, the software
/// renderer of CI: GL_MAX_TEXTURE_SIZE and GL_MAX_RENDERBUFFER_SIZE 16384, GL_MAX_UNIFORM_BLOCK_
/// SIZE 64 KiB); the third keeps the atlas's largest texture, the geometry outputs' RGBA32F
/// array (16 bytes a pixel), inside llvmpipe's 1 GiB a texture.
inline constexpr int kMaxImageSidePx = 16384;  // width_px, height_px: GL_MAX_TEXTURE_SIZE
inline constexpr int kMaxTiles = 256;  // max_tiles: GL_MAX_UNIFORM_BLOCK_SIZE 16 KiB / 64 B a pose
inline constexpr long long kMaxAtlasPixels = 1LL << 26;  // max_tiles x tile width x tile height

struct RendererConfig {
  CameraIntrinsics camera;
  int downscale = 1;  // tiles are camera.width/downscale x camera.height/downscale
  using Platform = EglPlatform;
  Platform platform = Platform::Auto;
  double near_m = 1.0, far_m = 500.0;  // clip planes (camera z)
  std::string shader_dir;              // empty: search (see shader_search_paths)
  int max_tiles = 64;                  // atlas capacity (poses per call)
  double grazing_darkening = 0.35;     // k_grazing above
  bool cull_back_faces = true;         // when the mesh says closed_outward (exact for closed
                                       // meshes: a back face is always hidden by a front one)
  int tiles_per_draw = 0;              // 0: all tiles in one instanced draw; k: draws of k
  bool force_geometry_shader = false;  // layer through a geometry shader even where the
                                       // vertex shader could (tests both paths)
  // Two more outputs per tile (Atlas::surface, Atlas::groups): the lead-frame point seen at
  // each pixel, and the emission split by temperature group - what the direct image update
  // needs for its one-render Jacobian and its photometric fit.
  bool geometry_outputs = false;

  /// Keys: camera (mapping, CameraIntrinsics::from_config), downscale, platform
  /// (auto|surfaceless|device), near_m, far_m, shader_dir, max_tiles, grazing_darkening,
  /// cull_back_faces, tiles_per_draw; all but camera optional.
  static RendererConfig from_config(const io::ConfigNode& node);
  /// The intrinsics of one tile (the camera after the downscale).
  CameraIntrinsics tile_camera() const { return camera.downscaled(downscale); }
};

/// Where shaders are looked for (io::shader_dirs): `explicit_dir` (when not empty),
/// $PRENAV_SHADER_DIR, the installed tree the code was loaded from, the configured install
/// dir, the build tree's copy. The first that holds the shaders is used.
std::vector<std::string> shader_search_paths(const std::string& explicit_dir);

/// The tiles of the last render. Valid until the next render() or the renderer's destruction.
class Atlas {
 public:
  int tile_count() const { return tile_count_; }
  int tile_width() const { return tile_width_; }
  int tile_height() const { return tile_height_; }
  /// CV_8UC1, tile_count() * tile_height() rows by tile_width() columns.
  const cv::Mat& image() const { return image_; }
  /// A view of tile k (no copy).
  cv::Mat tile(int k) const;
  /// With RendererConfig::geometry_outputs: tile k's lead-frame surface point (CV_32FC4:
  /// x_L, y_L, z_L in metres and 1 where the model covers the pixel, all 0 elsewhere) and its
  /// emission by temperature group (CV_8UC4: channel g holds the intensity where the pixel
  /// shows group g of Mesh::group, 0 in the other channels). Views, no copy.
  cv::Mat surface(int k) const;
  cv::Mat groups(int k) const;
  bool has_geometry_outputs() const { return !surface_.empty(); }
  /// Wall time of the render that made it: the draw (pose upload, draw calls, until the
  /// rasteriser is done) and the readback (the transfers into client memory).
  double draw_s() const { return draw_s_; }
  double readback_s() const { return readback_s_; }

 private:
  friend class BatchRenderer;
  cv::Mat image_, surface_, groups_;
  int tile_count_ = 0, tile_width_ = 0, tile_height_ = 0;
  double draw_s_ = 0.0, readback_s_ = 0.0;
};

/// Not thread-safe: use one renderer from one thread at a time (render() makes its context
/// current on the calling thread). Several renderers may live in one process.
class BatchRenderer {
 public:
  /// Creates the EGL context, compiles the shaders and uploads the mesh. Throws EglError when
  /// EGL or a context cannot be had, std::runtime_error for a shader or GL failure,
  /// std::invalid_argument for a bad configuration.
  BatchRenderer(const RendererConfig& config, const Mesh& mesh);
  ~BatchRenderer();
  BatchRenderer(const BatchRenderer&) = delete;
  BatchRenderer& operator=(const BatchRenderer&) = delete;

  /// Render poses[k] into tile k; 1 <= poses.size() <= max_tiles().
  const Atlas& render(const std::vector<geo::RelativePose>& poses);
  /// Replace the mesh's vertex attributes (positions, normals, temperatures, groups) by those
  /// of `mesh`, which must have the same vertices (a deformed or re-temperatured copy of it:
  /// the simulator's truth airframe); std::invalid_argument otherwise.
  void update_mesh(const Mesh& mesh);
  int max_tiles() const;
  const RendererConfig& config() const;
  /// The mesh's rotation pivot (render::Mesh::rotation_pivot_L_m), for the image search.
  const Eigen::Vector3f& model_rotation_pivot_L_m() const;
  /// The mesh's wing span (render::wing_span_L_m), for the image search's wing-bend parameter.
  const Eigen::Vector3f& model_wing_span_L_m() const;
  const EglContext& context() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace prenav::render
