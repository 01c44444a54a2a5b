#include <prenav/geo/units.hpp>
#include <prenav/io/config.hpp>
#include <prenav/update/image_update.hpp>

#include <cmath>

namespace prenav::update {

// ---- names ----------------------------------------------------------------------------

const char* search_name(SearchKind kind) { return io::name_of(kSearchNames, kind); }

std::vector<std::string> search_names() { return io::names_of(kSearchNames); }

SearchKind search_from_name(const std::string& name) {
  return io::parse_name(kSearchNames, name, "search");
}

const char* status_name(UpdateStatus status) { return io::name_of(kUpdateStatusNames, status); }

// ---- configuration ---------------------------------------------------------------------

namespace {
geo::Vec6 read_pose_vector(const io::ConfigNode& node, const std::string& position_key,
                           const std::string& attitude_key, const geo::Vec6& fallback) {
  geo::Vec6 v = fallback;
  v.head<3>() = node.get_vec3_or(position_key, fallback.head<3>());
  if (node.has(attitude_key)) v.tail<3>() = node.get_vec3(attitude_key) * geo::kDegToRad;
  for (int k = 0; k < 6; ++k) {
    if (!(v(k) > 0.0) || !std::isfinite(v(k))) {
      node.fail(k < 3 ? position_key : attitude_key, "every component must be > 0");
    }
  }
  return v;
}
}  // namespace

UpdateConfig UpdateConfig::from_config(const io::ConfigNode& node) {
  UpdateConfig c;
  c.search = node.get_enum_or("search", kSearchNames, c.search);
  if (node.has("metric")) c.metric = vision::MetricConfig::from_config(node.child("metric"));
  if (node.has("rotation_pivot_L_m")) c.rotation_pivot_L_m = node.get_vec3("rotation_pivot_L_m");
  c.min_frame_stddev = node.get_nonnegative_or("min_frame_stddev", c.min_frame_stddev);
  c.min_correlation = node.get_in_range_or("min_correlation", -1.0, 1.0, c.min_correlation);
  c.model_scale_sigma = node.get_in_range_or("model_scale_sigma", 0.0, 1.0, c.model_scale_sigma);
  c.model_attitude_sigma = node.get_in_range_or("model_attitude_sigma_deg", 0.0, 90.0,
                                                c.model_attitude_sigma * geo::kRadToDeg) *
                           geo::kDegToRad;
  if (node.has("occlusion")) {
    c.occlusion = vision::OcclusionConfig::from_config(node.child("occlusion"));
  }
  if (node.has("r_floor")) {
    const io::ConfigNode f = node.child("r_floor");
    c.r_floor_sigma =
        read_pose_vector(f, "sigma_position_m", "sigma_attitude_deg", c.r_floor_sigma);
    f.finish();
  }
  if (node.has("thesis")) {
    const io::ConfigNode t = node.child("thesis");
    ThesisSearchConfig& th = c.thesis;
    th.coarse_metric = t.get_enum_or("coarse_metric", vision::kMetricNames, th.coarse_metric);
    th.fine_metric = t.get_enum_or("fine_metric", vision::kMetricNames, th.coarse_metric);
    th.fine_fraction = t.get_in_range_or("fine_fraction", 1e-3, 0.999, th.fine_fraction);
    th.max_iterations = t.get_int_in_range_or("max_iterations", 1, 1000000, th.max_iterations);
    th.r_fit = t.get_enum_or("r_fit", kRFitNames, th.r_fit);
    th.downscale = t.get_int_in_range_or("downscale", 1, 16, th.downscale);
    t.finish();
  }
  if (node.has("gauss_newton")) {
    const io::ConfigNode g = node.child("gauss_newton");
    GaussNewtonConfig& gn = c.gauss_newton;
    if (g.has("levels")) {
      const int levels = g.get_int_in_range("levels", 1, 5);
      gn.downscales.clear();
      for (int l = levels - 1; l >= 0; --l) gn.downscales.push_back(1 << l);
      gn.max_iterations.assign(levels, 6);
      gn.blur_sigma_px.assign(levels, 1.0);
    }
    if (g.has("downscales")) {
      // Explicit levels, coarse to fine (the finest need not be full resolution).
      if (g.has("levels")) g.fail("downscales", "give levels or downscales, not both");
      const Eigen::VectorXd d = g.get_vector("downscales");
      if (d.size() < 1 || d.size() > 5) g.fail("downscales", "1 to 5 levels");
      gn.downscales.clear();
      for (int l = 0; l < d.size(); ++l) {
        if (d(l) != std::floor(d(l)) || d(l) < 1 || d(l) > 16) {
          g.fail("downscales", "every downscale must be an integer 1..16");
        }
        if (l > 0 && !(d(l) < d(l - 1))) g.fail("downscales", "must decrease, coarse to fine");
        gn.downscales.push_back(static_cast<int>(d(l)));
      }
      gn.max_iterations.assign(gn.downscales.size(), 6);
      gn.blur_sigma_px.assign(gn.downscales.size(), 1.0);
    }
    if (g.has("blur_sigma_px")) {
      const Eigen::VectorXd b =
          g.get_vector("blur_sigma_px", static_cast<int>(gn.downscales.size()));
      for (int l = 0; l < b.size(); ++l) {
        if (!(b(l) >= 0.0)) g.fail("blur_sigma_px", "every blur must be >= 0");
        gn.blur_sigma_px[l] = b(l);
      }
    }
    gn.central_differences = g.get_bool_or("central_differences", gn.central_differences);
    gn.start_basin_fd_steps = g.get_nonnegative_or("start_basin_fd_steps", gn.start_basin_fd_steps);
    gn.tracking_reuse_jacobian =
        g.get_bool_or("tracking_reuse_jacobian", gn.tracking_reuse_jacobian);
    if (g.has("max_iterations")) {
      const Eigen::VectorXd it =
          g.get_vector("max_iterations", static_cast<int>(gn.downscales.size()));
      for (int l = 0; l < it.size(); ++l) {
        if (!(it(l) >= 1.0)) g.fail("max_iterations", "every level needs >= 1 iteration");
        if (it(l) != std::floor(it(l)) || it(l) > 1e6) {
          g.fail("max_iterations", "every level's count must be an integer <= 1000000");
        }
        gn.max_iterations[l] = static_cast<int>(it(l));
      }
    }
    gn.fd_step = read_pose_vector(g, "fd_step_position_m", "fd_step_attitude_deg", gn.fd_step);
    gn.lambda0 = g.get_positive_or("lambda0", gn.lambda0);
    gn.step_tolerance = g.get_positive_or("step_tolerance", gn.step_tolerance);
    gn.coarse_step_tolerance = g.get_positive_or("coarse_step_tolerance", gn.coarse_step_tolerance);
    gn.max_step_sigma = g.get_positive_or("max_step_sigma", gn.max_step_sigma);
    gn.min_residual_sigma = g.get_nonnegative_or("min_residual_sigma", gn.min_residual_sigma);
    gn.prealign_iterations =
        g.get_int_in_range_or("prealign_iterations", 0, 100, gn.prealign_iterations);
    gn.prealign_retry_correlation =
        g.get_in_range_or("prealign_retry_correlation", -1.0, 1.0, gn.prealign_retry_correlation);
    gn.prealign_min_sigma_m = g.get_nonnegative_or("prealign_min_sigma_m", gn.prealign_min_sigma_m);
    g.finish();
  }
  if (node.has("direct")) {
    const io::ConfigNode d = node.child("direct");
    DirectConfig& dc = c.direct;
    dc.loss = d.get_enum_or("loss", kLossNames, dc.loss);
    dc.huber_k = d.get_in_range_or("huber_k", 0.1, 100.0, dc.huber_k);
    dc.tukey_c = d.get_in_range_or("tukey_c", 0.5, 100.0, dc.tukey_c);
    dc.informative_gradient = d.get_nonnegative_or("informative_gradient", dc.informative_gradient);
    dc.min_scale = d.get_positive_or("min_scale", dc.min_scale);
    dc.min_residual_sigma = d.get_nonnegative_or("min_residual_sigma", dc.min_residual_sigma);
    dc.group_gains = d.get_bool_or("group_gains", dc.group_gains);
    dc.background_plane = d.get_bool_or("background_plane", dc.background_plane);
    dc.min_group_px = d.get_int_in_range_or("min_group_px", 1, 1000000, dc.min_group_px);
    dc.roi_margin_px = d.get_int_in_range_or("roi_margin_px", 0, 10000, dc.roi_margin_px);
    dc.final_step_sigma = d.get_in_range_or("final_step_sigma", 0.0, 10.0, dc.final_step_sigma);
    dc.consider = d.get_bool_or("consider", dc.consider);
    dc.wing_bend = d.get_bool_or("wing_bend", dc.wing_bend);
    dc.part_separation = d.get_bool_or("part_separation", dc.part_separation);
    dc.part_root_m = d.get_nonnegative_or("part_root_m", dc.part_root_m);
    dc.part_sigma_m = d.get_nonnegative_or("part_sigma_m", dc.part_sigma_m);
    dc.part_sigma_deg = d.get_in_range_or("part_sigma_deg", 0.0, 45.0, dc.part_sigma_deg);
    dc.part_floor_m = d.get_nonnegative_or("part_floor_m", dc.part_floor_m);
    dc.part_floor_deg = d.get_in_range_or("part_floor_deg", 0.0, 45.0, dc.part_floor_deg);
    dc.part_false_alarm = d.get_in_range_or("part_false_alarm", 1e-12, 0.5, dc.part_false_alarm);
    dc.min_part_px = d.get_int_in_range_or("min_part_px", 1, 1000000, dc.min_part_px);
    d.finish();
  }
  if (node.has("sigma_point")) {
    const io::ConfigNode s = node.child("sigma_point");
    SigmaPointConfig& sp = c.sigma_point;
    sp.kappa = s.get_in_range_or("kappa", -5.9, 100.0, sp.kappa);
    sp.max_iterations = s.get_int_in_range_or("max_iterations", 1, 1000000, sp.max_iterations);
    sp.min_shrink = s.get_in_range_or("min_shrink", 0.01, 1.0, sp.min_shrink);
    sp.step_tolerance = s.get_positive_or("step_tolerance", sp.step_tolerance);
    sp.fd_step = read_pose_vector(s, "fd_step_position_m", "fd_step_attitude_deg", sp.fd_step);
    sp.min_residual_sigma = s.get_nonnegative_or("min_residual_sigma", sp.min_residual_sigma);
    sp.downscale = s.get_int_in_range_or("downscale", 1, 16, sp.downscale);
    s.finish();
  }
  node.finish();
  return c;
}

std::vector<int> UpdateConfig::required_downscales() const {
  switch (search) {
    case SearchKind::kThesis:
      return {thesis.downscale};
    case SearchKind::kGaussNewton:
    case SearchKind::kDirect:
      return gauss_newton.downscales;
    case SearchKind::kSigmaPoint:
      return {sigma_point.downscale};
  }
  return {};
}

}  // namespace prenav::update
