#include <prenav/geo/rotation.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/io/config.hpp>
#include <prenav/sim/truth_frames.hpp>
#include <prenav/vision/undistort.hpp>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>

namespace prenav::sim {

namespace fs = std::filesystem;
using geo::kDegToRad;

bool TruthAirframeConfig::any() const {
  return scale_sigma > 0.0 || wing_tip_deflection_m != 0.0 || wing_tip_deflection_sigma_m > 0.0 ||
         wing_flex_sigma_m > 0.0 || control_surface_sigma_rad > 0.0 ||
         boom_elevation_sigma_rad > 0.0 || boom_azimuth_sigma_rad > 0.0 ||
         boom_extension_sigma_m > 0.0 || shape_sigma_m > 0.0;
}

bool TruthOpticsConfig::any() const {
  return focal_sigma > 0.0 || principal_point_sigma_px > 0.0 || boresight_sigma_rad > 0.0 ||
         lever_arm_sigma_m > 0.0 || time_offset_sigma_s > 0.0 || distortion_sigma > 0.0;
}

// ---- configuration ---------------------------------------------------------------------------

bool TruthConfig::draws_frames() const {
  const TruthIrConfig ir0;
  const TruthSensorConfig s0;
  const bool ir_any = ir.temperature_sigma > 0.0 || ir.engine_sigma > 0.0 ||
                      ir.sun_gradient != 0.0 || ir.gamma != ir0.gamma || ir.gamma_sigma > 0.0;
  const bool sensor_any = sensor.supersample != s0.supersample || sensor.blur_sigma_px > 0.0 ||
                          sensor.noise_sigma > 0.0 || sensor.fixed_gain_sigma > 0.0 ||
                          sensor.fixed_offset_sigma > 0.0 || sensor.gain_drift_sigma > 0.0 ||
                          sensor.offset_drift_sigma > 0.0 || sensor.agc || sensor.dead_pixels > 0;
  return enabled && (!model_path.empty() || !exclude_parts.empty() || airframe.any() || ir_any ||
                     sensor_any || optics.any() || background.enabled);
}

TruthConfig read_truth_config(const io::ConfigNode& node, const std::string& base_dir) {
  TruthConfig c;
  c.enabled = true;
  if (node.has("model")) {
    fs::path p = node.get_string("model");
    if (p.is_relative()) p = fs::path(base_dir) / p;
    if (!fs::exists(p)) node.fail("model", "no such file: " + p.string());
    c.model_path = p.lexically_normal().string();
  }
  if (node.has("exclude_parts")) {
    c.exclude_parts = node.get_string_list("exclude_parts");
  }
  if (node.has("airframe")) {
    const io::ConfigNode a = node.child("airframe");
    TruthAirframeConfig& f = c.airframe;
    f.scale_sigma = a.get_in_range_or("scale_sigma", 0.0, 0.2, 0.0);
    f.wing_tip_deflection_m = a.get_in_range_or("wing_tip_deflection_m", -5.0, 5.0, 0.0);
    f.wing_tip_deflection_sigma_m = a.get_in_range_or("wing_tip_deflection_sigma_m", 0.0, 5.0, 0.0);
    f.wing_flex_sigma_m = a.get_in_range_or("wing_flex_sigma_m", 0.0, 5.0, 0.0);
    f.wing_flex_tau_s = a.get_positive_or("wing_flex_tau_s", f.wing_flex_tau_s);
    f.control_surface_sigma_rad =
        a.get_in_range_or("control_surface_sigma_deg", 0.0, 30.0, 0.0) * kDegToRad;
    f.control_surface_tau_s = a.get_positive_or("control_surface_tau_s", f.control_surface_tau_s);
    f.boom_elevation_sigma_rad =
        a.get_in_range_or("boom_elevation_sigma_deg", 0.0, 30.0, 0.0) * kDegToRad;
    f.boom_azimuth_sigma_rad =
        a.get_in_range_or("boom_azimuth_sigma_deg", 0.0, 30.0, 0.0) * kDegToRad;
    f.boom_extension_sigma_m = a.get_in_range_or("boom_extension_sigma_m", 0.0, 10.0, 0.0);
    f.boom_tau_s = a.get_positive_or("boom_tau_s", f.boom_tau_s);
    f.shape_sigma_m = a.get_in_range_or("shape_sigma_m", 0.0, 2.0, 0.0);
    f.shape_wavelength_m =
        a.get_in_range_or("shape_wavelength_m", 0.5, 200.0, f.shape_wavelength_m);
    a.finish();
  }
  if (node.has("ir")) {
    const io::ConfigNode r = node.child("ir");
    TruthIrConfig& i = c.ir;
    i.temperature_sigma = r.get_in_range_or("temperature_sigma", 0.0, 1.0, 0.0);
    i.engine_sigma = r.get_in_range_or("engine_sigma", 0.0, 1.0, 0.0);
    i.sun_gradient = r.get_in_range_or("sun_gradient", 0.0, 1.0, 0.0);
    i.gamma = r.get_in_range_or("gamma", 0.2, 5.0, i.gamma);
    i.gamma_sigma = r.get_in_range_or("gamma_sigma", 0.0, 1.0, 0.0);
    r.finish();
  }
  if (node.has("sensor")) {
    const io::ConfigNode s = node.child("sensor");
    TruthSensorConfig& e = c.sensor;
    e.supersample = s.get_int_in_range_or("supersample", 1, 8, e.supersample);
    e.blur_sigma_px = s.get_in_range_or("blur_sigma_px", 0.0, 20.0, 0.0);
    e.noise_sigma = s.get_in_range_or("noise_sigma", 0.0, 128.0, 0.0);
    e.fixed_gain_sigma = s.get_in_range_or("fixed_gain_sigma", 0.0, 0.5, 0.0);
    e.fixed_offset_sigma = s.get_in_range_or("fixed_offset_sigma", 0.0, 64.0, 0.0);
    e.gain_drift_sigma = s.get_in_range_or("gain_drift_sigma", 0.0, 0.5, 0.0);
    e.offset_drift_sigma = s.get_in_range_or("offset_drift_sigma", 0.0, 64.0, 0.0);
    e.drift_tau_s = s.get_positive_or("drift_tau_s", e.drift_tau_s);
    e.agc = s.get_bool_or("agc", e.agc);
    e.agc_tau_s = s.get_positive_or("agc_tau_s", e.agc_tau_s);
    e.dead_pixels = s.get_int_in_range_or("dead_pixels", 0, 100000, 0);
    s.finish();
  }
  if (node.has("optics")) {
    const io::ConfigNode o = node.child("optics");
    TruthOpticsConfig& p = c.optics;
    p.focal_sigma = o.get_in_range_or("focal_sigma", 0.0, 0.2, 0.0);
    p.principal_point_sigma_px = o.get_in_range_or("principal_point_sigma_px", 0.0, 50.0, 0.0);
    p.boresight_sigma_rad = o.get_in_range_or("boresight_sigma_deg", 0.0, 10.0, 0.0) * kDegToRad;
    p.lever_arm_sigma_m = o.get_in_range_or("lever_arm_sigma_m", 0.0, 1.0, 0.0);
    p.time_offset_sigma_s = o.get_in_range_or("time_offset_sigma_s", 0.0, 1.0, 0.0);
    p.distortion_sigma = o.get_in_range_or("distortion_sigma", 0.0, 1.0, 0.0);
    o.finish();
  }
  if (node.has("background")) {
    const io::ConfigNode b = node.child("background");
    TruthBackgroundConfig& g = c.background;
    g.enabled = true;
    g.sky_zenith = b.get_in_range_or("sky_zenith", 0.0, 255.0, g.sky_zenith);
    g.sky_horizon = b.get_in_range_or("sky_horizon", 0.0, 255.0, g.sky_horizon);
    g.ground = b.get_in_range_or("ground", 0.0, 255.0, g.ground);
    g.cloud_cover = b.get_in_range_or("cloud_cover", 0.0, 1.0, g.cloud_cover);
    g.cloud_contrast = b.get_in_range_or("cloud_contrast", -255.0, 255.0, g.cloud_contrast);
    g.cloud_scale_rad =
        b.get_in_range_or("cloud_scale_deg", 0.1, 90.0, g.cloud_scale_rad / kDegToRad) * kDegToRad;
    g.cloud_drift_rad_per_s = b.get_in_range_or("cloud_drift_deg_per_s", -10.0, 10.0,
                                                g.cloud_drift_rad_per_s / kDegToRad) *
                              kDegToRad;
    g.cloud_evolve_s = b.get_positive_or("cloud_evolve_s", g.cloud_evolve_s);
    b.finish();
  }
  if (node.has("motion")) {
    const io::ConfigNode m = node.child("motion");
    TruthMotionConfig& v = c.motion;
    v.lead = m.get_bool_or("lead", false);
    if (m.has("lead_roll_sigma_deg") != m.has("lead_roll_tau_s")) {
      m.fail(m.has("lead_roll_sigma_deg") ? "lead_roll_sigma_deg" : "lead_roll_tau_s",
             "give lead_roll_sigma_deg and lead_roll_tau_s together");
    }
    if (m.has("lead_roll_sigma_deg")) {
      v.lead_roll_sigma_rad = m.get_in_range("lead_roll_sigma_deg", 0.0, 45.0) * kDegToRad;
      v.lead_roll_tau_s = m.get_positive("lead_roll_tau_s");
    }
    dynamics::WanderConfig& w = v.receiver;
    const geo::Vec3 ps = m.get_vec3_or("receiver_position_sigma_m", geo::Vec3::Zero());
    const geo::Vec3 as = m.get_vec3_or("receiver_attitude_sigma_deg", geo::Vec3::Zero());
    if ((ps.array() < 0.0).any()) m.fail("receiver_position_sigma_m", "sigmas must be >= 0");
    if ((as.array() < 0.0).any()) m.fail("receiver_attitude_sigma_deg", "sigmas must be >= 0");
    w.position_sigma_m = ps;
    w.attitude_sigma_rad = as * kDegToRad;
    w.position_tau_s = m.get_positive_or("receiver_position_tau_s", w.position_tau_s);
    w.attitude_tau_s = m.get_positive_or("receiver_attitude_tau_s", w.attitude_tau_s);
    w.turbulence_position_sigma_m =
        m.get_in_range_or("turbulence_position_sigma_m", 0.0, 10.0, 0.0);
    w.turbulence_attitude_sigma_rad =
        m.get_in_range_or("turbulence_attitude_sigma_deg", 0.0, 10.0, 0.0) * kDegToRad;
    w.turbulence_tau_s = m.get_positive_or("turbulence_tau_s", w.turbulence_tau_s);
    m.finish();
  }
  node.finish();
  return c;
}

// ---- the frames -------------------------------------------------------------------------------

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return s;
}

bool name_has(const std::string& lowered, std::initializer_list<const char*> keys) {
  return std::any_of(keys.begin(), keys.end(),
                     [&](const char* k) { return lowered.find(k) != std::string::npos; });
}

// Value noise on a 3-D lattice, smoothly interpolated: the clouds' fractal field.
double hash01(std::int64_t x, std::int64_t y, std::int64_t z, std::uint64_t seed) {
  std::uint64_t h = seed ^ (static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ULL) ^
                    (static_cast<std::uint64_t>(y) * 0xC2B2AE3D27D4EB4FULL) ^
                    (static_cast<std::uint64_t>(z) * 0x165667B19E3779F9ULL);
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ULL;
  h ^= h >> 29;
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

double value_noise(double x, double y, double z, std::uint64_t seed) {
  const double fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy),
             iz = static_cast<std::int64_t>(fz);
  const auto s = [](double t) { return t * t * (3.0 - 2.0 * t); };
  const double u = s(x - fx), v = s(y - fy), w = s(z - fz);
  double c[2][2][2];
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b)
      for (int d = 0; d < 2; ++d) c[a][b][d] = hash01(ix + a, iy + b, iz + d, seed);
  const auto lerp = [](double p, double q, double t) { return p + (q - p) * t; };
  return lerp(lerp(lerp(c[0][0][0], c[1][0][0], u), lerp(c[0][1][0], c[1][1][0], u), v),
              lerp(lerp(c[0][0][1], c[1][0][1], u), lerp(c[0][1][1], c[1][1][1], u), v), w);
}

double fbm(double x, double y, double z, std::uint64_t seed) {
  double sum = 0.0, amp = 0.5, norm = 0.0;
  for (int o = 0; o < 4; ++o) {
    sum += amp * value_noise(x, y, z, seed + static_cast<std::uint64_t>(o) * 7919u);
    norm += amp;
    amp *= 0.5;
    x *= 2.03;
    y *= 2.03;
    z *= 1.7;
  }
  return sum / norm;
}

enum Part : std::uint8_t { kBody, kWing, kSurface, kBoom };

}  // namespace

struct TruthFrames::Impl {
  TruthConfig cfg;
  render::CameraIntrinsics camera;  // the believed sensor camera
  render::CameraIntrinsics canvas;  // the truth render's pinhole (finer, wider)
  int k = 1;
  double margin = 0.0;
  std::unique_ptr<render::BatchRenderer> renderer;
  render::Mesh base;               // the truth airframe as loaded (parts excluded)
  render::Mesh mesh;               // this run's, deformed and re-temperatured
  std::vector<std::uint8_t> part;  // per vertex
  std::vector<float> span_weight;  // wing bending profile per vertex, 0 root .. 1 tip
  struct Surface {
    std::vector<std::uint32_t> vertices;
    Eigen::Vector3f hinge_point, hinge_axis;
  };
  std::vector<Surface> surfaces;
  std::vector<std::uint32_t> boom_vertices;
  Eigen::Vector3f boom_pivot;
  bool time_varying = false;

  // The run's draws.
  double scale = 1.0, tip_deflection = 0.0, gamma = 1.0;
  dynamics::SpectralProcess flex, boom_elev, boom_az, boom_ext, gain_drift, offset_drift;
  std::vector<dynamics::SpectralProcess> surface_angle;
  std::vector<Eigen::Vector3f> shape_k, shape_a;
  std::vector<float> shape_phase;
  cv::Mat fixed_gain, fixed_offset;
  std::vector<std::pair<cv::Point, std::uint8_t>> dead;
  TrueCamera true_camera;
  bool remap = false;
  cv::Mat map_x, map_y;  // fine sensor grid -> canvas
  cv::Mat rays;          // per sensor pixel, the unit ray in the true camera (CV_32FC3)
  std::uint64_t cloud_seed = 0;
  std::mt19937_64 noise_rng;
  bool agc_started = false;
  double agc_lo = 0.0, agc_hi = 255.0, last_t = 0.0;

  void classify() {
    part.assign(base.positions_L.size(), kBody);
    std::map<std::string, std::vector<std::uint32_t>> surface_parts;
    for (const render::MeshPart& p : base.parts) {
      const std::string n = lower(p.name + " " + p.material);
      Part kind = kBody;
      if (name_has(n, {"ruddevator", "aileron", "elevator", "rudder", "flap"})) {
        kind = kSurface;
      } else if (name_has(n, {"boom"})) {
        kind = kBoom;
      } else if (name_has(n, {"wing", "nacelle", "pylon", "inlet", "exhaust", "engine"})) {
        kind = kWing;
      }
      for (std::uint32_t i = p.first_index; i < p.first_index + p.index_count; ++i) {
        const std::uint32_t v = base.indices[i];
        part[v] = kind;
        if (kind == kSurface) surface_parts[p.name].push_back(v);
      }
    }
    // Wing bending: zero at the wing root, quadratic to the tip (render::wing_span_weights).
    span_weight = render::wing_span_weights(base);
    // Control surfaces hinge at their leading edge, along their longer cross axis.
    for (auto& [name, verts] : surface_parts) {
      std::sort(verts.begin(), verts.end());
      verts.erase(std::unique(verts.begin(), verts.end()), verts.end());
      Eigen::AlignedBox3f box;
      for (std::uint32_t v : verts) box.extend(base.positions_L[v]);
      Surface s;
      s.vertices = verts;
      s.hinge_point = Eigen::Vector3f(box.max().x(), box.center().y(), box.center().z());
      const Eigen::Vector3f d = box.sizes();
      s.hinge_axis = d.z() > d.y() ? Eigen::Vector3f::UnitZ() : Eigen::Vector3f::UnitY();
      surfaces.push_back(s);
    }
    for (std::size_t v = 0; v < part.size(); ++v) {
      if (part[v] == kBoom) boom_vertices.push_back(static_cast<std::uint32_t>(v));
    }
  }

  // The run's temperatures: per material around the sidecar's, the engines together, warmer
  // upper surfaces.
  void draw_temperatures(std::mt19937_64& rng) {
    std::normal_distribution<double> n(0.0, 1.0);
    mesh.temperature = base.temperature;
    const double engine = cfg.ir.engine_sigma * n(rng);
    std::map<std::string, double> offset;
    for (const render::MeshPart& p : base.parts) {
      const std::string m = lower(p.material.empty() ? p.name : p.material);
      if (offset.count(m) == 0) offset[m] = cfg.ir.temperature_sigma * n(rng);
      const bool is_engine = name_has(lower(p.name + " " + p.material),
                                      {"nacelle", "inlet", "exhaust", "pylon", "engine"});
      for (std::uint32_t i = p.first_index; i < p.first_index + p.index_count; ++i) {
        const std::uint32_t v = base.indices[i];
        double t = base.temperature[v] + offset[m] + (is_engine ? engine : 0.0);
        t += cfg.ir.sun_gradient * std::max(0.0f, -base.normals_L[v].z());
        mesh.temperature[v] = static_cast<float>(std::clamp(t, 0.02, 1.0));
      }
    }
  }

  void deform(double t) {
    const TruthAirframeConfig& a = cfg.airframe;
    const double tip = tip_deflection + (flex.empty() ? 0.0 : flex.value(t)(0));
    for (std::size_t v = 0; v < base.positions_L.size(); ++v) {
      Eigen::Vector3f p = base.positions_L[v] * static_cast<float>(scale);
      for (std::size_t j = 0; j < shape_k.size(); ++j) {
        p += shape_a[j] * std::sin(shape_k[j].dot(base.positions_L[v]) + shape_phase[j]);
      }
      p.z() -= static_cast<float>(tip) * span_weight[v];  // z down: the tips bend up
      mesh.positions_L[v] = p;
      mesh.normals_L[v] = base.normals_L[v];
    }
    for (std::size_t s = 0; s < surfaces.size(); ++s) {
      const double angle = surface_angle[s].empty() ? 0.0 : surface_angle[s].value(t)(0);
      const Eigen::Matrix3f R =
          Eigen::AngleAxisf(static_cast<float>(angle), surfaces[s].hinge_axis).toRotationMatrix();
      const Eigen::Vector3f h = surfaces[s].hinge_point * static_cast<float>(scale);
      for (std::uint32_t v : surfaces[s].vertices) {
        mesh.positions_L[v] = h + R * (mesh.positions_L[v] - h);
        mesh.normals_L[v] = R * mesh.normals_L[v];
      }
    }
    if (!boom_vertices.empty() &&
        (a.boom_elevation_sigma_rad > 0.0 || a.boom_azimuth_sigma_rad > 0.0 ||
         a.boom_extension_sigma_m > 0.0)) {
      const double de = boom_elev.empty() ? 0.0 : boom_elev.value(t)(0);
      const double da = boom_az.empty() ? 0.0 : boom_az.value(t)(0);
      const double dx = boom_ext.empty() ? 0.0 : boom_ext.value(t)(0);
      const Eigen::Vector3f pivot = boom_pivot * static_cast<float>(scale);
      // Lowered further (pitch down about y) and swung (about z).
      const Eigen::Matrix3f R =
          (Eigen::AngleAxisf(static_cast<float>(da), Eigen::Vector3f::UnitZ()) *
           Eigen::AngleAxisf(static_cast<float>(-de), Eigen::Vector3f::UnitY()))
              .toRotationMatrix();
      float reach = 0.0f;
      for (std::uint32_t v : boom_vertices)
        reach = std::max(reach, (mesh.positions_L[v] - pivot).norm());
      for (std::uint32_t v : boom_vertices) {
        Eigen::Vector3f r = mesh.positions_L[v] - pivot;
        const float along = reach > 0.0f ? r.norm() / reach : 0.0f;
        if (r.norm() > 0.0f) r += r.normalized() * static_cast<float>(dx) * along;  // telescoping
        mesh.positions_L[v] = pivot + R * r;
        mesh.normals_L[v] = R * mesh.normals_L[v];
      }
    }
  }

  // The fine (supersampled) distorted sensor grid in canvas coordinates, and each sensor
  // pixel's ray in the true camera.
  void build_maps() {
    const render::CameraIntrinsics& c = true_camera.intrinsics;
    const int W = camera.width, H = camera.height;
    const bool lens = c.distorted();
    const auto undistort = [&](const std::vector<cv::Point2d>& px) {
      return vision::normalised_rays(c, px);
    };
    remap = cfg.optics.any() || lens || margin > 0.0;
    if (remap) {
      std::vector<cv::Point2d> px;
      px.reserve(static_cast<std::size_t>(W * k) * static_cast<std::size_t>(H * k));
      for (int i = 0; i < H * k; ++i) {
        for (int j = 0; j < W * k; ++j) {
          px.emplace_back((j + 0.5) / k - 0.5, (i + 0.5) / k - 0.5);
        }
      }
      const std::vector<cv::Point2d> n = undistort(px);
      map_x.create(H * k, W * k, CV_32F);
      map_y.create(H * k, W * k, CV_32F);
      for (int i = 0; i < H * k; ++i) {
        for (int j = 0; j < W * k; ++j) {
          const cv::Point2d& q = n[static_cast<std::size_t>(i * W * k + j)];
          map_x.at<float>(i, j) = static_cast<float>(canvas.fx * q.x + canvas.cx);
          map_y.at<float>(i, j) = static_cast<float>(canvas.fy * q.y + canvas.cy);
        }
      }
    }
    if (cfg.background.enabled) {
      std::vector<cv::Point2d> px;
      for (int i = 0; i < H; ++i)
        for (int j = 0; j < W; ++j) px.emplace_back(j, i);
      const std::vector<cv::Point2d> n = undistort(px);
      rays.create(H, W, CV_32FC3);
      for (int i = 0; i < H; ++i) {
        for (int j = 0; j < W; ++j) {
          const cv::Point2d& q = n[static_cast<std::size_t>(i * W + j)];
          const Eigen::Vector3d r = Eigen::Vector3d(q.x, q.y, 1.0).normalized();
          rays.at<cv::Vec3f>(i, j) = cv::Vec3f(static_cast<float>(r.x()), static_cast<float>(r.y()),
                                               static_cast<float>(r.z()));
        }
      }
    }
  }

  // The sky, clouds and ground seen at each sensor pixel (radiance, 8-bit scale).
  cv::Mat background(double t, const geo::Mat3& C_c_n) const {
    const TruthBackgroundConfig& b = cfg.background;
    cv::Mat sky(camera.height, camera.width, CV_32F);
    const Eigen::Matrix3f C = C_c_n.cast<float>();
    // Cover fraction -> threshold of the fbm field (its values spread ~ 0.3..0.7).
    const double threshold = 0.68 - 0.36 * b.cloud_cover;
    for (int i = 0; i < sky.rows; ++i) {
      for (int j = 0; j < sky.cols; ++j) {
        const cv::Vec3f r = rays.at<cv::Vec3f>(i, j);
        const Eigen::Vector3f n = C * Eigen::Vector3f(r[0], r[1], r[2]);
        const double el = std::asin(std::clamp(-static_cast<double>(n.z()), -1.0, 1.0));
        double L;
        if (el < 0.0) {
          L = b.ground + 6.0 * (fbm(n.x() * 40.0, n.y() * 40.0, 0.0, cloud_seed + 99) - 0.5);
        } else {
          L = b.sky_horizon +
              (b.sky_zenith - b.sky_horizon) * (1.0 - std::exp(-el / (10.0 * kDegToRad)));
          if (b.cloud_cover > 0.0) {
            const double az = std::atan2(static_cast<double>(n.y()), static_cast<double>(n.x())) +
                              b.cloud_drift_rad_per_s * t;
            const double u = az * std::cos(el) / b.cloud_scale_rad;
            const double v = el / b.cloud_scale_rad;
            const double d = fbm(u, v, t / b.cloud_evolve_s, cloud_seed);
            const double x = std::clamp((d - threshold) / 0.12, 0.0, 1.0);
            L += b.cloud_contrast * x * x * (3.0 - 2.0 * x);
          }
        }
        sky.at<float>(i, j) = static_cast<float>(L);
      }
    }
    return sky;
  }
};

TruthFrames::TruthFrames(const TruthConfig& config, const render::RendererConfig& renderer,
                         const render::Mesh& truth_mesh,
                         const dynamics::FormationGeometry& geometry)
    : impl_(std::make_unique<Impl>()) {
  Impl& I = *impl_;
  I.cfg = config;
  I.camera = renderer.camera;
  I.k = std::max(1, config.sensor.supersample);
  // A lens, or a true camera other than the believed one, needs a wider canvas than the view.
  I.margin = config.optics.any() || renderer.camera.distorted() ? 0.12 : 0.0;
  I.canvas = renderer.camera;
  I.canvas.distortion = render::DistortionModel::kNone;
  I.canvas.fx = renderer.camera.fx * I.k;
  I.canvas.fy = renderer.camera.fy * I.k;
  I.canvas.cx = I.k * (renderer.camera.cx + 0.5) - 0.5 + I.k * renderer.camera.width * I.margin;
  I.canvas.cy = I.k * (renderer.camera.cy + 0.5) - 0.5 + I.k * renderer.camera.height * I.margin;
  I.canvas.width =
      static_cast<int>(std::lround(I.k * renderer.camera.width * (1.0 + 2.0 * I.margin)));
  I.canvas.height =
      static_cast<int>(std::lround(I.k * renderer.camera.height * (1.0 + 2.0 * I.margin)));
  // The truth airframe, less the excluded parts.
  I.base = truth_mesh;
  if (!config.exclude_parts.empty()) {
    std::vector<std::uint32_t> kept;
    std::vector<render::MeshPart> parts;
    for (const render::MeshPart& p : truth_mesh.parts) {
      const std::string n = lower(p.name + " " + p.material);
      bool out = false;
      for (const std::string& e : config.exclude_parts)
        out = out || n.find(lower(e)) != std::string::npos;
      if (out) continue;
      render::MeshPart q = p;
      q.first_index = static_cast<std::uint32_t>(kept.size());
      kept.insert(kept.end(), truth_mesh.indices.begin() + p.first_index,
                  truth_mesh.indices.begin() + p.first_index + p.index_count);
      parts.push_back(q);
    }
    if (kept.empty())
      throw std::invalid_argument("truth.exclude_parts leaves no part of the model");
    I.base.indices = kept;
    I.base.parts = parts;
  }
  I.mesh = I.base;
  I.boom_pivot = geometry.boom_pivot_L_m.cast<float>();
  I.classify();
  I.time_varying =
      config.airframe.wing_flex_sigma_m > 0.0 || config.airframe.control_surface_sigma_rad > 0.0 ||
      config.airframe.boom_elevation_sigma_rad > 0.0 ||
      config.airframe.boom_azimuth_sigma_rad > 0.0 || config.airframe.boom_extension_sigma_m > 0.0;
  render::RendererConfig rc = renderer;
  rc.camera = I.canvas;
  rc.downscale = 1;
  rc.max_tiles = 1;
  rc.geometry_outputs = false;
  I.renderer = std::make_unique<render::BatchRenderer>(rc, I.base);
}

TruthFrames::~TruthFrames() = default;

TrueCamera TruthFrames::start_run(std::mt19937_64& rng, double t0_s) {
  Impl& I = *impl_;
  const TruthConfig& c = I.cfg;
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // Airframe.
  const TruthAirframeConfig& a = c.airframe;
  I.scale = 1.0 + a.scale_sigma * n(rng);
  I.tip_deflection = a.wing_tip_deflection_m + a.wing_tip_deflection_sigma_m * n(rng);
  const double w_max = 20.0;
  I.flex = dynamics::SpectralProcess::gauss_markov(a.wing_flex_sigma_m, a.wing_flex_tau_s, w_max,
                                                   16, rng, t0_s);
  I.surface_angle.clear();
  for (std::size_t s = 0; s < I.surfaces.size(); ++s) {
    I.surface_angle.push_back(dynamics::SpectralProcess::gauss_markov(
        a.control_surface_sigma_rad, a.control_surface_tau_s, w_max, 16, rng, t0_s));
  }
  I.boom_elev = dynamics::SpectralProcess::gauss_markov(a.boom_elevation_sigma_rad, a.boom_tau_s,
                                                        w_max, 16, rng, t0_s);
  I.boom_az = dynamics::SpectralProcess::gauss_markov(a.boom_azimuth_sigma_rad, a.boom_tau_s, w_max,
                                                      16, rng, t0_s);
  I.boom_ext = dynamics::SpectralProcess::gauss_markov(a.boom_extension_sigma_m, a.boom_tau_s,
                                                       w_max, 16, rng, t0_s);
  I.shape_k.clear();
  I.shape_a.clear();
  I.shape_phase.clear();
  if (a.shape_sigma_m > 0.0) {
    // Six plane waves of random direction: RMS displacement sigma (each wave sigma / sqrt(3)).
    for (int j = 0; j < 6; ++j) {
      const Eigen::Vector3f dir =
          Eigen::Vector3f(static_cast<float>(n(rng)), static_cast<float>(n(rng)),
                          static_cast<float>(n(rng)))
              .normalized();
      I.shape_k.push_back(dir * static_cast<float>(2.0 * geo::kPi / a.shape_wavelength_m));
      const double amp = a.shape_sigma_m * std::sqrt(2.0 / 6.0);
      I.shape_a.push_back(Eigen::Vector3f(static_cast<float>(n(rng)), static_cast<float>(n(rng)),
                                          static_cast<float>(n(rng))) *
                          static_cast<float>(amp / std::sqrt(3.0)));
      I.shape_phase.push_back(static_cast<float>(2.0 * geo::kPi * u(rng)));
    }
  }
  I.draw_temperatures(rng);
  I.deform(t0_s);
  I.renderer->update_mesh(I.mesh);
  I.gamma = std::max(0.2, c.ir.gamma + c.ir.gamma_sigma * n(rng));
  // Sensor.
  const TruthSensorConfig& e = c.sensor;
  const cv::Size size(I.camera.width, I.camera.height);
  I.fixed_gain = cv::Mat(size, CV_32F, cv::Scalar(1.0));
  I.fixed_offset = cv::Mat(size, CV_32F, cv::Scalar(0.0));
  if (e.fixed_gain_sigma > 0.0 || e.fixed_offset_sigma > 0.0) {
    for (int i = 0; i < size.height; ++i) {
      for (int j = 0; j < size.width; ++j) {
        I.fixed_gain.at<float>(i, j) = static_cast<float>(1.0 + e.fixed_gain_sigma * n(rng));
        I.fixed_offset.at<float>(i, j) = static_cast<float>(e.fixed_offset_sigma * n(rng));
      }
    }
  }
  I.gain_drift = dynamics::SpectralProcess::gauss_markov(e.gain_drift_sigma, e.drift_tau_s, 2.0, 16,
                                                         rng, t0_s);
  I.offset_drift = dynamics::SpectralProcess::gauss_markov(e.offset_drift_sigma, e.drift_tau_s, 2.0,
                                                           16, rng, t0_s);
  I.dead.clear();
  for (int d = 0; d < e.dead_pixels; ++d) {
    I.dead.emplace_back(cv::Point(static_cast<int>(u(rng) * size.width) % size.width,
                                  static_cast<int>(u(rng) * size.height) % size.height),
                        u(rng) < 0.5 ? 0 : 255);
  }
  I.noise_rng.seed(rng());
  I.cloud_seed = rng();
  I.agc_started = false;
  // The true camera.
  const TruthOpticsConfig& o = c.optics;
  TrueCamera& tc = I.true_camera;
  tc = TrueCamera{};
  tc.intrinsics = I.camera;
  const double focal = 1.0 + o.focal_sigma * n(rng);
  tc.intrinsics.fx *= focal;
  tc.intrinsics.fy *= focal;
  tc.intrinsics.cx += o.principal_point_sigma_px * n(rng);
  tc.intrinsics.cy += o.principal_point_sigma_px * n(rng);
  const double dist = 1.0 + o.distortion_sigma * n(rng);
  for (double& d : tc.intrinsics.distortion_coefficients) d *= dist;
  const geo::Vec3 b(o.boresight_sigma_rad * n(rng), o.boresight_sigma_rad * n(rng),
                    o.boresight_sigma_rad * n(rng));
  tc.rotation = geo::exp_so3(-b);  // the true camera axes turned by b
  tc.lever_arm_error_W_m = geo::Vec3(n(rng), n(rng), n(rng)) * o.lever_arm_sigma_m;
  tc.time_offset_s = o.time_offset_sigma_s * n(rng);
  I.build_maps();
  return tc;
}

cv::Mat TruthFrames::frame(double t_s, const geo::RelativePose& pose, const geo::Mat3& C_c_n) {
  Impl& I = *impl_;
  const TruthConfig& c = I.cfg;
  if (I.time_varying) {
    I.deform(t_s);
    I.renderer->update_mesh(I.mesh);
  }
  const cv::Mat canvas = I.renderer->render({pose}).tile(0);
  // Radiance and coverage on the fine sensor grid, then integrated over each pixel's area.
  cv::Mat radiance, coverage;
  canvas.convertTo(radiance, CV_32F);
  cv::threshold(radiance, coverage, 0.0, 1.0, cv::THRESH_BINARY);
  if (I.remap) {
    cv::Mat r2, c2;
    cv::remap(radiance, r2, I.map_x, I.map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0.0);
    cv::remap(coverage, c2, I.map_x, I.map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0.0);
    radiance = r2;
    coverage = c2;
  }
  const cv::Size size(I.camera.width, I.camera.height);
  if (radiance.size() != size) {
    cv::Mat r2, c2;
    cv::resize(radiance, r2, size, 0, 0, cv::INTER_AREA);
    cv::resize(coverage, c2, size, 0, 0, cv::INTER_AREA);
    radiance = r2;
    coverage = c2;
  }
  // The scene: the tanker where it covers the pixel, the background elsewhere.
  cv::Mat L = radiance;
  if (c.background.enabled) {
    const cv::Mat sky = I.background(t_s, C_c_n);
    L = radiance + (1.0 - coverage).mul(sky);
  }
  // Detector response, optics, fixed pattern, drift, noise.
  if (I.gamma != 1.0) {
    cv::Mat x = L / 255.0;
    cv::max(x, 0.0, x);
    cv::pow(x, I.gamma, x);
    L = x * 255.0;
  }
  if (c.sensor.blur_sigma_px > 0.0) {
    cv::GaussianBlur(L, L, cv::Size(), c.sensor.blur_sigma_px, c.sensor.blur_sigma_px);
  }
  const double g = 1.0 + (I.gain_drift.empty() ? 0.0 : I.gain_drift.value(t_s)(0));
  const double off = I.offset_drift.empty() ? 0.0 : I.offset_drift.value(t_s)(0);
  L = L.mul(I.fixed_gain) * g + I.fixed_offset + off;
  if (c.sensor.noise_sigma > 0.0) {
    cv::Mat noise(size, CV_32F);
    cv::RNG rng(I.noise_rng());
    rng.fill(noise, cv::RNG::NORMAL, 0.0, c.sensor.noise_sigma);
    L += noise;
  }
  // Into 8 bits: the AGC maps the scene's robust range to 16..240, smoothed over frames.
  cv::Mat out;
  if (c.sensor.agc) {
    std::vector<float> v(L.begin<float>(), L.end<float>());
    const auto lo_it = v.begin() + static_cast<long>(0.005 * static_cast<double>(v.size()));
    std::nth_element(v.begin(), lo_it, v.end());
    const double lo = *lo_it;
    const auto hi_it = v.begin() + static_cast<long>(0.999 * static_cast<double>(v.size() - 1));
    std::nth_element(v.begin(), hi_it, v.end());
    const double hi = std::max(lo + 1.0, static_cast<double>(*hi_it));
    if (!I.agc_started) {
      I.agc_lo = lo;
      I.agc_hi = hi;
      I.agc_started = true;
    } else {
      const double alpha = 1.0 - std::exp(-std::max(0.0, t_s - I.last_t) / c.sensor.agc_tau_s);
      I.agc_lo += alpha * (lo - I.agc_lo);
      I.agc_hi += alpha * (hi - I.agc_hi);
    }
    const double scale = 224.0 / std::max(1.0, I.agc_hi - I.agc_lo);
    L.convertTo(out, CV_8U, scale, 16.0 - I.agc_lo * scale);
  } else {
    L.convertTo(out, CV_8U);
  }
  for (const auto& [p, level] : I.dead) out.at<std::uint8_t>(p) = level;
  I.last_t = t_s;
  return out;
}

}  // namespace prenav::sim
