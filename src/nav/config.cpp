#include <prenav/geo/units.hpp>
#include <prenav/io/config.hpp>
#include <prenav/nav/navigator.hpp>

#include <filesystem>

namespace prenav::nav {

namespace fs = std::filesystem;

NavigatorConfig read_navigator_config(const std::string& path,
                                      const std::vector<std::string>& config_dirs,
                                      const std::vector<std::string>& other_top_level_keys) {
  const io::ConfigNode root = io::ConfigNode::load_file(path);
  const fs::path dir = fs::absolute(path).parent_path();
  NavigatorConfig c;
  if (root.has("navigator")) {
    const io::ConfigNode n = root.child("navigator");
    c.mode = n.get_enum_or("mode", kWorkerModeNames, c.mode);
    c.frame_policy = n.get_enum_or("frame_policy", kFramePolicyNames, c.frame_policy);
    c.history_s = n.get_in_range_or("history_s", 0.1, 3600.0, c.history_s);
    c.max_frame_rate_hz = n.get_in_range_or("max_frame_rate_hz", 0.01, 1000.0, c.max_frame_rate_hz);
    c.max_gap_intervals = n.get_in_range_or("max_gap_intervals", 1.0, 1e9, c.max_gap_intervals);
    c.vision_timeout_s = n.get_in_range_or("vision_timeout_s", 0.01, 3600.0, c.vision_timeout_s);
    // Protection levels (filter/protection.hpp) and alert limits.
    c.protection.integrity_risk =
        n.get_in_range_or("integrity_risk", 1e-12, 0.5, c.protection.integrity_risk);
    c.protection.fault_probability =
        n.get_in_range_or("fault_probability", 1e-12, 1.0, c.protection.fault_probability);
    c.protection.fault_hypotheses =
        n.get_int_in_range_or("fault_hypotheses", 0, filter::RelativeNavFilter::kMaxFaultHypotheses,
                              c.protection.fault_hypotheses);
    c.alert_limits.precontact_m =
        n.get_in_range_or("alert_limit_precontact_m", 0.01, 1000.0, c.alert_limits.precontact_m);
    c.alert_limits.contact_m =
        n.get_in_range_or("alert_limit_contact_m", 0.01, 1000.0, c.alert_limits.contact_m);
    n.finish();
  }
  // Presets: the file's folder, its parent, then the given folders.
  std::vector<std::string> dirs{dir.string(), dir.parent_path().string()};
  dirs.insert(dirs.end(), config_dirs.begin(), config_dirs.end());
  c.filter = filter::load_filter_config(root.child("filter"), dirs);
  c.has_image = root.has("image");
  if (c.has_image) {
    const io::ConfigNode img = root.child("image");
    fs::path model = img.get_string("model");
    if (model.is_relative()) model = dir / model;
    if (!fs::exists(model)) img.fail("model", "no such file: " + model.string());
    c.image.model_path = model.lexically_normal().string();
    if (img.has("renderer"))
      c.image.renderer = render::RendererConfig::from_config(img.child("renderer"));
    if (img.has("update")) c.image.update = update::UpdateConfig::from_config(img.child("update"));
    c.image.extra_R_sigma.head<3>() =
        img.get_vec3_or("extra_R_sigma_position_m", c.image.extra_R_sigma.head<3>());
    c.image.extra_R_sigma.tail<3>() =
        img.get_vec3_or("extra_R_sigma_attitude_deg", geo::Vec3::Zero()) * geo::kDegToRad;
    if ((c.image.extra_R_sigma.array() < 0.0).any())
      img.fail("extra_R_sigma_position_m", "sigmas must be >= 0");
    img.finish();
  }
  for (const std::string& k : other_top_level_keys) {
    if (root.has(k)) (void)root.child(k);  // the caller reads it
  }
  root.finish();
  return c;
}

}  // namespace prenav::nav
