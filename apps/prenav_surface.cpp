// prenav_surface: cost surfaces of the image metrics (thesis section 4.1). A frame is rendered
// at the truth pose (pre-contact or contact) and compared with renders perturbed in one degree
// of freedom (1D sweeps, +/-20 deg and +/-40 ft as in section 4.1.1) or two (2D surfaces).
// Degrees of freedom are the thesis's: x, y, z translations along the body axes (x forward,
// y right, z down; the wing holds the lead's attitude, so these are the lead's axes) and roll,
// pitch, yaw of the lead about its body axes through the mid-fuselage pivot of the image
// update. Writes CSV (feet and degrees, the thesis's units) and, through
// scripts/plot_surface.py, PNG line plots and heat maps.
//
// The tanker, camera and update settings: the project's KC-135R and the 320x256 test camera by
// default; --scenario takes a scenario's (its image sensor's model, camera and update, its
// formation's boom), --model another tanker's sidecar (its boom and rotation pivot with it).
#include <prenav/dynamics/formation.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/io/config.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/sim/scenario.hpp>
#include <prenav/update/image_update.hpp>
#include <prenav/vision/metrics.hpp>

#include <CLI/CLI.hpp>
#include <fmt/core.h>
#include <fmt/ostream.h>

#include "cli.hpp"
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

using prenav::geo::kDegToRad;

namespace {

namespace fs = std::filesystem;
using prenav::geo::Mat3;
using prenav::geo::RelativePose;
using prenav::geo::Vec3;
constexpr double kFt = 0.3048;
const std::vector<std::string> kDofs{"x", "y", "z", "roll", "pitch", "yaw"};

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The wing camera at p_cam_L, boresight the lead's x axis pitched up (section 2.10: +28 deg).
RelativePose camera_pose(const Vec3& p_cam_L, double pitch_up_rad) {
  const Vec3 z_c(std::cos(pitch_up_rad), 0.0, -std::sin(pitch_up_rad));
  const Vec3 x_c(0.0, 1.0, 0.0);
  Mat3 C_c_L;
  C_c_L << x_c, z_c.cross(x_c), z_c;
  RelativePose p;
  p.C_L_c = C_c_L.transpose();
  p.s_c = p.C_L_c * (-p_cam_L);
  return p;
}

// Perturb: translation t_L (lead axes) and rotation phi_L about the lead's body axes through
// the pivot p_L, both mapped into the camera frame.
RelativePose perturbed(const RelativePose& truth, const Vec3& t_L, const Vec3& phi_L,
                       const Vec3& pivot_L) {
  const Mat3 E = prenav::geo::exp_so3(truth.C_L_c * phi_L);
  return RelativePose{
      truth.s_c + truth.C_L_c * t_L - (E - Mat3::Identity()) * truth.C_L_c * pivot_L,
      E * truth.C_L_c};
}

int dof_index(const std::string& name) {
  for (int k = 0; k < 6; ++k) {
    if (kDofs[k] == name) return k;
  }
  throw UsageError("unknown degree of freedom '" + name + "' (expected x, y, z, roll, pitch, yaw)");
}

// The value of step i of n over the dof's range, in feet or degrees.
double sweep_value(int dof, int i, int n, double range_ft, double range_deg) {
  const double range = dof < 3 ? range_ft : range_deg;
  return n == 1 ? 0.0 : -range + 2.0 * range * i / (n - 1);
}

void apply(int dof, double value, Vec3& t_L, Vec3& phi_L) {
  if (dof < 3) {
    t_L(dof) += value * kFt;
  } else {
    phi_L(dof - 3) += value * kDegToRad;
  }
}

struct Scorer {
  prenav::render::BatchRenderer& renderer;
  prenav::vision::MetricConfig metric;
  prenav::vision::FeatureImage ref;

  std::vector<double> score(const std::vector<RelativePose>& poses) {
    std::vector<double> out;
    const int batch = renderer.max_tiles();
    for (std::size_t start = 0; start < poses.size(); start += batch) {
      const std::size_t end = std::min(poses.size(), start + batch);
      const std::vector<RelativePose> chunk(poses.begin() + start, poses.begin() + end);
      const prenav::render::Atlas& atlas = renderer.render(chunk);
      std::vector<cv::Mat> tiles;
      tiles.reserve(static_cast<std::size_t>(atlas.tile_count()));
      for (int k = 0; k < atlas.tile_count(); ++k) tiles.push_back(atlas.tile(k));
      const std::vector<double> s = prenav::vision::score_tiles(tiles, ref, metric);
      out.insert(out.end(), s.begin(), s.end());
    }
    return out;
  }
};

std::string find_plot_script() {
  std::vector<std::string> candidates;
  if (const char* src = std::getenv("PRENAV_SOURCE_DIR")) {
    candidates.push_back(std::string(src) + "/scripts/plot_surface.py");
  }
  candidates.push_back(std::string(PRENAV_SOURCE_DIR) + "/scripts/plot_surface.py");
  candidates.push_back(std::string(PRENAV_CONFIG_INSTALL_DIR) + "/../scripts/plot_surface.py");
  for (const std::string& c : candidates) {
    if (fs::exists(c)) return c;
  }
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "prenav_surface: image-metric cost surfaces about the truth pose (thesis section 4.1)"};
  std::string config_path;
  std::string scenario_path;
  std::string model_arg;
  std::string out_dir = "surfaces";
  std::string metric_arg = "all";
  std::string pair_arg;
  std::string position_arg = "both";
  int steps = 41;
  double range_ft = 40.0, range_deg = 20.0;
  bool thesis_figures = false, no_plot = false;
  app.add_option("--config", config_path,
                 "update config (YAML with an 'update' mapping; its metric settings are used)");
  app.add_option("--scenario", scenario_path,
                 "a scenario YAML: its image sensor's model, camera and update settings and its "
                 "formation's boom")
      ->excludes("--config");
  app.add_option("--model", model_arg,
                 "a tanker model sidecar (default: assets/kc135r.yaml, or the scenario's): its "
                 "boom places the camera, its rotation pivot turns the renders");
  app.add_option("--out", out_dir, "output folder for CSV and PNG files");
  app.add_option("--metric", metric_arg, "ssd | gradient | gradient_threshold | all");
  app.add_option("--pair", pair_arg,
                 "two degrees of freedom for a 2D surface, e.g. x,pitch (default: 1D sweeps)");
  app.add_option("--position", position_arg, "precontact | contact | both");
  app.add_option("--steps", steps, "samples per degree of freedom (odd keeps 0 on the grid)");
  app.add_option("--range-ft", range_ft, "translation half-range (ft)");
  app.add_option("--range-deg", range_deg, "rotation half-range (deg)");
  app.add_flag("--thesis-figures", thesis_figures,
               "the 1D sweeps and the 2D surfaces of figures 4.1-4.18, every metric");
  app.add_flag("--no-plot", no_plot, "write CSV only");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << "prenav_surface: " << e.what() << " (see --help)\n";
    return 2;
  }

  try {
    if (steps < 2 || steps > 401) throw UsageError("--steps must be 2..401");
    if (!(range_ft > 0.0) || !(range_deg > 0.0)) throw UsageError("ranges must be > 0");
    std::vector<prenav::vision::Metric> metrics;
    if (metric_arg == "all") {
      metrics = {prenav::vision::Metric::kSsd, prenav::vision::Metric::kGradient,
                 prenav::vision::Metric::kGradientThreshold};
    } else {
      try {
        metrics = {prenav::vision::metric_from_name(metric_arg)};
      } catch (const std::invalid_argument& e) {
        throw UsageError(e.what());
      }
    }
    std::vector<std::string> positions;
    if (position_arg == "both") {
      positions = {"precontact", "contact"};
    } else if (position_arg == "precontact" || position_arg == "contact") {
      positions = {position_arg};
    } else {
      throw UsageError("--position must be precontact, contact or both");
    }
    // Jobs: (position, metric, pair) with pair empty for the 1D sweeps.
    struct Job {
      std::string position;
      prenav::vision::Metric metric;
      std::vector<int> pair;
    };
    std::vector<Job> jobs;
    if (thesis_figures) {
      using M = prenav::vision::Metric;
      const auto add = [&](const char* pos, M m, int a, int b) {
        jobs.push_back({pos, m, a < 0 ? std::vector<int>{} : std::vector<int>{a, b}});
      };
      for (M m : {M::kSsd, M::kGradient, M::kGradientThreshold}) add("precontact", m, -1, -1);
      add("precontact", M::kSsd, 0, 3);                // 4.2 x-roll
      add("precontact", M::kSsd, 0, 4);                // 4.3 x-pitch
      add("precontact", M::kSsd, 2, 4);                // 4.4 z-pitch
      add("contact", M::kSsd, 0, 3);                   // 4.5
      add("contact", M::kSsd, 0, 4);                   // 4.6
      add("precontact", M::kGradient, 0, 3);           // 4.8
      add("precontact", M::kGradient, 1, 5);           // 4.9 y-yaw
      add("precontact", M::kGradient, 1, 3);           // 4.10 y-roll
      add("precontact", M::kGradient, 2, 4);           // 4.11 z-pitch
      add("contact", M::kGradient, 0, 3);              // 4.12
      add("contact", M::kGradient, 0, 4);              // 4.13
      add("precontact", M::kGradientThreshold, 0, 3);  // 4.15
      add("precontact", M::kGradientThreshold, 0, 4);  // 4.16
      add("contact", M::kGradientThreshold, 0, 3);     // 4.17
      add("contact", M::kGradientThreshold, 0, 4);     // 4.18
    } else {
      std::vector<int> pair;
      if (!pair_arg.empty()) {
        const auto comma = pair_arg.find(',');
        if (comma == std::string::npos) throw UsageError("--pair needs two names: dof1,dof2");
        pair = {dof_index(pair_arg.substr(0, comma)), dof_index(pair_arg.substr(comma + 1))};
        if (pair[0] == pair[1]) throw UsageError("--pair needs two different degrees of freedom");
      }
      for (const auto& p : positions) {
        for (auto m : metrics) jobs.push_back({p, m, pair});
      }
    }

    prenav::update::UpdateConfig ucfg;
    prenav::render::RendererConfig rcfg;
    rcfg.camera.fx = rcfg.camera.fy = 300.0;  // the test camera: 320x256, 56 deg wide
    rcfg.camera.cx = 159.5;
    rcfg.camera.cy = 127.5;
    rcfg.camera.width = 320;
    rcfg.camera.height = 256;
    std::string model_path = std::string(PRENAV_SOURCE_DIR) + "/assets/kc135r.yaml";
    prenav::dynamics::FormationGeometry formation;
    if (!config_path.empty()) {
      const auto root = prenav::io::ConfigNode::load_file(config_path);
      ucfg = prenav::update::UpdateConfig::from_config(root.child("update"));
      root.finish();  // an update file: any other top-level key is a mistake
    }
    if (!scenario_path.empty()) {
      const prenav::sim::Scenario sc =
          prenav::sim::read_scenario(scenario_path, prenav::apps::config_dirs());
      if (sc.image.model_path.empty()) {
        throw UsageError("--scenario: " + scenario_path + " has no image sensor");
      }
      ucfg = sc.image.update;
      rcfg.camera = sc.image.renderer.camera;
      model_path = sc.image.model_path;
      formation = sc.formation.geometry;
    }
    if (!model_arg.empty()) {
      model_path = model_arg;
      // Its boom places the camera: a sidecar without one is refused, not given another's.
      const prenav::render::ModelFormation f = prenav::render::read_model_formation(model_path);
      if (const std::string missing = f.missing(); !missing.empty()) {
        throw UsageError("--model: " + model_path + " lacks " + missing +
                         " (its boom places the camera at pre-contact)");
      }
      prenav::sim::take_model_boom(formation, f);
    } else if (scenario_path.empty()) {
      formation = prenav::dynamics::FormationGeometry{};
    }
    const prenav::render::Mesh mesh = prenav::render::load_model(model_path);
    const Vec3 pivot = ucfg.rotation_pivot_L_m.value_or(mesh.rotation_pivot_L_m.cast<double>());
    try {
      fs::create_directories(out_dir);
    } catch (const std::exception& e) {
      throw UsageError("--out: cannot create '" + out_dir + "': " + e.what());
    }
    prenav::render::BatchRenderer renderer(rcfg, mesh);
    const Vec3 nozzle = formation.nozzle_L_m();

    for (const Job& job : jobs) {
      const RelativePose truth = camera_pose(
          nozzle + (job.position == "precontact" ? Vec3(-20.0, 0.0, 6.0) : Vec3(-15.0, 0.0, 3.0)),
          28.0 * kDegToRad);
      prenav::vision::MetricConfig metric = ucfg.metric;
      metric.metric = job.metric;
      const cv::Mat frame = renderer.render({truth}).tile(0).clone();
      Scorer scorer{renderer, metric, prenav::vision::make_feature(frame, metric)};
      const std::string mname = prenav::vision::metric_name(job.metric);
      std::vector<RelativePose> poses;
      std::string path;
      if (job.pair.empty()) {
        for (int d = 0; d < 6; ++d) {
          for (int i = 0; i < steps; ++i) {
            Vec3 t = Vec3::Zero(), phi = Vec3::Zero();
            apply(d, sweep_value(d, i, steps, range_ft, range_deg), t, phi);
            poses.push_back(perturbed(truth, t, phi, pivot));
          }
        }
        const std::vector<double> s = scorer.score(poses);
        path = fmt::format("{}/sweep_{}_{}.csv", out_dir, job.position, mname);
        std::ofstream f(path);
        f << "dof,value,unit,score\n";
        for (int d = 0; d < 6; ++d) {
          for (int i = 0; i < steps; ++i) {
            fmt::print(f, "{},{:.6g},{},{:.9g}\n", kDofs[d],
                       sweep_value(d, i, steps, range_ft, range_deg), d < 3 ? "ft" : "deg",
                       s[d * steps + i]);
          }
        }
      } else {
        const int a = job.pair[0], b = job.pair[1];
        for (int i = 0; i < steps; ++i) {
          for (int j = 0; j < steps; ++j) {
            Vec3 t = Vec3::Zero(), phi = Vec3::Zero();
            apply(a, sweep_value(a, i, steps, range_ft, range_deg), t, phi);
            apply(b, sweep_value(b, j, steps, range_ft, range_deg), t, phi);
            poses.push_back(perturbed(truth, t, phi, pivot));
          }
        }
        const std::vector<double> s = scorer.score(poses);
        path = fmt::format("{}/surface_{}_{}_{}_{}.csv", out_dir, job.position, mname, kDofs[a],
                           kDofs[b]);
        std::ofstream f(path);
        fmt::print(f, "{},{},score\n", kDofs[a], kDofs[b]);
        for (int i = 0; i < steps; ++i) {
          for (int j = 0; j < steps; ++j) {
            fmt::print(f, "{:.6g},{:.6g},{:.9g}\n", sweep_value(a, i, steps, range_ft, range_deg),
                       sweep_value(b, j, steps, range_ft, range_deg), s[i * steps + j]);
          }
        }
      }
      std::cout << "wrote " << path << "\n";
    }

    if (!no_plot) {
      const std::string script = find_plot_script();
      if (script.empty()) {
        std::cerr << "prenav_surface: scripts/plot_surface.py not found (set PRENAV_SOURCE_DIR); "
                     "CSV written, no plots\n";
        return 1;
      }
      const std::string cmd = "/usr/bin/python3 '" + script + "' '" + out_dir + "'";
      if (std::system(cmd.c_str()) != 0) {
        std::cerr << "prenav_surface: plotting failed: " << cmd << "\n";
        return 1;
      }
    }
  } catch (const UsageError& e) {
    std::cerr << "prenav_surface: " << e.what() << " (see --help)\n";
    return 2;
  } catch (const prenav::io::ConfigError& e) {
    std::cerr << "prenav_surface: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "prenav_surface: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
