#include <prenav/io/config.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/render/camera.hpp>

#include <stdexcept>
#include <string>
#include <utility>

namespace prenav::render {

CameraIntrinsics CameraIntrinsics::from_config(const io::ConfigNode& node) {
  CameraIntrinsics c;
  c.fx = node.get_positive("fx_px");
  c.fy = node.get_positive("fy_px");
  c.cx = node.get_double("cx_px");
  c.cy = node.get_double("cy_px");
  c.width = node.get_int("width_px");
  c.height = node.get_int("height_px");
  // The renderer draws the camera's image whole (at downscale 1): at most a texture's side.
  for (const auto& [key, v] :
       {std::pair<const char*, int>{"width_px", c.width}, {"height_px", c.height}}) {
    if (v <= 0) node.fail(key, "must be > 0, got " + std::to_string(v));
    if (v > kMaxImageSidePx) {
      node.fail(key, "must be at most " + std::to_string(kMaxImageSidePx) +
                         " (the renderer's largest texture side), got " + std::to_string(v));
    }
  }
  if (node.has("distortion_model")) {
    const std::string name = node.get_string("distortion_model");
    const std::optional<DistortionModel> m = distortion_model_of(name);
    if (!m) {
      node.fail("distortion_model",
                "must be none, radtan (radial-tangential) or equidistant, got '" + name + "'");
    }
    c.distortion = *m;
  }
  if (node.has("distortion_coefficients")) {
    const Eigen::VectorXd d = node.get_vector("distortion_coefficients", 4);
    for (int k = 0; k < 4; ++k) c.distortion_coefficients[static_cast<std::size_t>(k)] = d(k);
    if (c.distortion == DistortionModel::kNone && d.cwiseAbs().maxCoeff() > 0.0) {
      node.fail("distortion_coefficients", "non-zero coefficients need a distortion_model");
    }
  }
  node.finish();
  return c;
}

std::optional<DistortionModel> distortion_model_of(const std::string& name) {
  if (name == "radial-tangential" || name == "pinhole-radtan") return DistortionModel::kRadTan;
  if (name == "equi" || name == "fisheye") return DistortionModel::kEquidistant;
  return io::value_of(kDistortionModelNames, name);
}

CameraIntrinsics CameraIntrinsics::downscaled(int factor) const {
  if (factor < 1) throw std::invalid_argument("downscale factor must be >= 1");
  if (factor == 1) return *this;
  const double f = factor;
  CameraIntrinsics c;
  c.fx = fx / f;
  c.fy = fy / f;
  c.cx = (cx + 0.5) / f - 0.5;
  c.cy = (cy + 0.5) / f - 0.5;
  c.width = width / factor;
  c.height = height / factor;
  c.distortion = distortion;  // a property of the lens, in normalised coordinates
  c.distortion_coefficients = distortion_coefficients;
  if (c.width < 1 || c.height < 1) {
    throw std::invalid_argument("downscale factor leaves an empty image");
  }
  return c;
}

}  // namespace prenav::render
