#include <prenav/render/batch_renderer.hpp>
#include <prenav/update/pose_renderer.hpp>

#include <stdexcept>

namespace prenav::update {

BatchPoseRenderer::BatchPoseRenderer(render::BatchRenderer& renderer) : renderer_(renderer) {}

std::vector<cv::Mat> BatchPoseRenderer::render(const std::vector<geo::RelativePose>& poses) {
  const render::Atlas& atlas = renderer_.render(poses);
  std::vector<cv::Mat> tiles;
  tiles.reserve(atlas.tile_count());
  for (int k = 0; k < atlas.tile_count(); ++k) tiles.push_back(atlas.tile(k));
  return tiles;
}

int BatchPoseRenderer::max_tiles() const { return renderer_.max_tiles(); }

cv::Size BatchPoseRenderer::tile_size() const {
  const render::CameraIntrinsics c = renderer_.config().tile_camera();
  return {c.width, c.height};
}

std::optional<geo::Vec3> BatchPoseRenderer::model_wing_span_L_m() const {
  const Eigen::Vector3f s = renderer_.model_wing_span_L_m();
  if (!(s.y() > s.x())) return std::nullopt;
  return s.cast<double>();
}

std::optional<geo::Vec3> BatchPoseRenderer::model_rotation_pivot_L_m() const {
  return renderer_.model_rotation_pivot_L_m().cast<double>();
}

int BatchPoseRenderer::downscale() const { return renderer_.config().downscale; }

render::CameraIntrinsics BatchPoseRenderer::tile_camera() const {
  return renderer_.config().tile_camera();
}

bool BatchPoseRenderer::has_geometry() const { return renderer_.config().geometry_outputs; }

GeometryTile BatchPoseRenderer::render_geometry(const geo::RelativePose& pose) {
  const render::Atlas& atlas = renderer_.render({pose});
  return {atlas.tile(0), atlas.surface(0), atlas.groups(0), atlas.draw_s(), atlas.readback_s()};
}

GeometryTile PoseRenderer::render_geometry(const geo::RelativePose& /*pose*/) {
  throw std::logic_error("this renderer has no geometry outputs");
}

RendererPyramid::RendererPyramid(const render::RendererConfig& config, const render::Mesh& mesh,
                                 const std::vector<int>& downscales) {
  for (int d : downscales) {
    render::RendererConfig c = config;
    c.downscale = d;
    renderers_.push_back(std::make_unique<render::BatchRenderer>(c, mesh));
    adapters_.push_back(std::make_unique<BatchPoseRenderer>(*renderers_.back()));
  }
}

RendererPyramid::~RendererPyramid() = default;

std::vector<PoseRenderer*> RendererPyramid::levels() const {
  std::vector<PoseRenderer*> out;
  for (const auto& a : adapters_) out.push_back(a.get());
  return out;
}

}  // namespace prenav::update
