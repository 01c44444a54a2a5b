// Python bindings (pybind11): the navigator, the renderer and the scenario runner, with NumPy
// arrays for frames, poses and covariances. Built by the project's CMake as the module
// `prenav` (build/python/); README shows a replay in five lines.
#include <prenav/eval/summary.hpp>
#include <prenav/io/config.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/io/dataset_writer.hpp>
#include <prenav/nav/navigator.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/render/model.hpp>
#include <prenav/sim/monte_carlo.hpp>
#include <prenav/sim/scenario.hpp>

#include <cstdlib>
#include <memory>
#include <optional>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <string>
#include <thread>
#include <vector>

namespace py = pybind11;
using namespace pybind11::literals;  // NOLINT(google-build-using-namespace): "name"_a

namespace {

std::vector<std::string> config_dirs() {
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("PRENAV_CONFIG_DIR"); env != nullptr && *env != '\0') {
    dirs.emplace_back(env);
  }
  dirs.emplace_back(PRENAV_SOURCE_DIR "/config");
  dirs.emplace_back(PRENAV_CONFIG_INSTALL_DIR);
  return dirs;
}

py::object to_python(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

// ---- initial states ---------------------------------------------------------------------

py::dict initial_state_dict(const prenav::filter::NominalState& x,
                            const std::optional<prenav::filter::Mat24>& P0) {
  py::dict d;
  d["t_s"] = x.wing.t_s;
  d["wing_C_b_e"] = x.wing.C_b_e;
  d["wing_v_eb_e_m_per_s"] = x.wing.v_eb_e;
  d["wing_p_eb_e_m"] = x.wing.p_eb_e;
  d["wing_accel_bias_m_per_s2"] = x.accel_bias_b;
  d["wing_gyro_bias_rad_per_s"] = x.gyro_bias_b;
  d["lead_p_L_e_m"] = x.lead.p_L_e;
  d["lead_v_L_L_m_per_s"] = x.lead.v_L_L;
  d["lead_rpy_rad"] = x.lead.rpy_rad;
  if (P0) d["covariance"] = *P0;
  return d;
}

prenav::filter::NominalState nominal_of(const py::dict& d) {
  prenav::filter::NominalState x;
  x.wing.t_s = d["t_s"].cast<double>();
  x.wing.C_b_e = d["wing_C_b_e"].cast<Eigen::Matrix3d>();
  x.wing.v_eb_e = d["wing_v_eb_e_m_per_s"].cast<Eigen::Vector3d>();
  x.wing.p_eb_e = d["wing_p_eb_e_m"].cast<Eigen::Vector3d>();
  if (d.contains("wing_accel_bias_m_per_s2"))
    x.accel_bias_b = d["wing_accel_bias_m_per_s2"].cast<Eigen::Vector3d>();
  if (d.contains("wing_gyro_bias_rad_per_s"))
    x.gyro_bias_b = d["wing_gyro_bias_rad_per_s"].cast<Eigen::Vector3d>();
  x.lead.t_s = x.wing.t_s;
  x.lead.p_L_e = d["lead_p_L_e_m"].cast<Eigen::Vector3d>();
  x.lead.v_L_L = d["lead_v_L_L_m_per_s"].cast<Eigen::Vector3d>();
  x.lead.rpy_rad = d["lead_rpy_rad"].cast<Eigen::Vector3d>();
  return x;
}

// ---- datasets -----------------------------------------------------------------------------

// A recorded dataset's events in time order: IMU samples as the replay builds them and
// frames (read when fed).
struct Dataset {
  explicit Dataset(const std::string& dir) : data(prenav::io::load_dataset(dir)) {}
  prenav::io::Dataset data;

  py::dict initial_state() const {
    if (!data.initial) throw std::runtime_error(data.root + ": no initial_state.yaml");
    return initial_state_dict(data.initial->x, data.initial->P0);
  }
  py::list events() const {
    py::list out;
    std::int64_t previous = data.initial ? data.initial->t_ns : 0;
    std::size_t next_image = 0;
    for (const prenav::io::ImuRecord& r : data.imu_records) {
      if (r.t_ns <= previous) continue;
      const prenav::ins::ImuSample s = prenav::io::imu_sample_of(r, previous);
      previous = r.t_ns;
      out.append(py::make_tuple("imu", s.t_s, s.dt_s, s.dtheta_ib_b, s.dv_ib_b));
      for (; next_image < data.images.size() && data.images[next_image].t_ns <= r.t_ns;
           ++next_image) {
        const prenav::io::ImageRecord& i = data.images[next_image];
        out.append(py::make_tuple("frame", prenav::io::to_s(i.t_ns), i.path));
      }
    }
    return out;
  }
  py::array_t<std::uint8_t> read_frame(const std::string& path) const {
    prenav::io::ImageRecord record;
    record.path = path;
    prenav::io::DataIssue issue;
    cv::Mat m = prenav::io::read_image(record, data.root + "/cam0/data.csv", cv::Size(), &issue);
    if (m.empty()) throw std::runtime_error(issue.text());
    if (m.type() != CV_8UC1) m.convertTo(m, CV_8U);
    py::array_t<std::uint8_t> a({m.rows, m.cols});
    for (int r = 0; r < m.rows; ++r) std::memcpy(a.mutable_data(r, 0), m.ptr(r), m.cols);
    return a;
  }
};

// ---- the navigator --------------------------------------------------------------------------

cv::Mat frame_view(const py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>& a) {
  if (a.ndim() != 2) throw std::invalid_argument("a frame is a 2-D uint8 array (rows, columns)");
  return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_8UC1,
                 const_cast<std::uint8_t*>(a.data()));
}

py::dict solution_dict(const prenav::nav::Solution& s) {
  const prenav::nav::Health& h = s.health;
  py::dict health(
      "last_outcome"_a = prenav::nav::outcome_name(h.last_outcome),
      "last_frame_t_s"_a = h.last_frame_t_s, "consecutive_rejections"_a = h.consecutive_rejections,
      "reacquiring"_a = h.reacquiring, "reacquisitions"_a = h.reacquisitions,
      "vision_ok"_a = h.vision_ok, "vision_degraded_s"_a = h.vision_degraded_s,
      "covariance_repairs"_a = h.covariance_repairs, "covariance_finite"_a = h.covariance_finite,
      "accepted"_a = h.counts.accepted, "frames_received"_a = h.frames_received,
      "frames_dropped_busy"_a = h.frames_dropped_busy);
  return py::dict("t_s"_a = s.t_s, "covariance_t_s"_a = s.covariance_t_s,
                  "p_LW_W_m"_a = s.relative.p_LW_W_m, "C_L_W"_a = s.relative.C_L_W,
                  "cov_W"_a = s.relative.cov_W, "p_LW_n_m"_a = s.relative.p_LW_n_m,
                  "C_L_n"_a = s.relative.C_L_n, "cov_n"_a = s.relative.cov_n,
                  "s_c_m"_a = s.camera.s_c, "C_L_c"_a = s.camera.C_L_c, "cov_c"_a = s.cov_camera,
                  "v_L_L_m_per_s"_a = s.v_L_L_m_per_s, "v_LW_W_m_per_s"_a = s.v_LW_W_m_per_s,
                  "health"_a = health);
}

class Navigator {
 public:
  Navigator(const std::string& config_path, const py::dict& initial_state) {
    const prenav::nav::NavigatorConfig c =
        prenav::nav::read_navigator_config(config_path, config_dirs());
    const prenav::filter::NominalState x = nominal_of(initial_state);
    const prenav::filter::Mat24 P0 = initial_state.contains("covariance")
                                         ? initial_state["covariance"].cast<prenav::filter::Mat24>()
                                         : c.filter.initial_covariance();
    nav_ = std::make_unique<prenav::nav::RelativeNavigator>(c, x, P0);
  }
  std::string feed_imu(double t_s, double dt_s, const Eigen::Vector3d& dtheta,
                       const Eigen::Vector3d& dv) {
    return prenav::io::name_of(prenav::nav::kImuStatusNames,
                               nav_->feed_imu(prenav::ins::ImuSample{t_s, dt_s, dtheta, dv}));
  }
  std::string feed_frame(
      double t_s, const py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>& f) {
    const cv::Mat view = frame_view(f);
    const py::gil_scoped_release unlocked;
    return prenav::nav::outcome_name(nav_->feed_frame(t_s, view).outcome);
  }
  // One event of Dataset.events().
  std::string feed(const py::tuple& e, const Dataset& d) {
    const std::string kind = e[0].cast<std::string>();
    if (kind == "imu") {
      return feed_imu(e[1].cast<double>(), e[2].cast<double>(), e[3].cast<Eigen::Vector3d>(),
                      e[4].cast<Eigen::Vector3d>());
    }
    return feed_frame(e[1].cast<double>(), d.read_frame(e[2].cast<std::string>()));
  }
  void flush() {
    const py::gil_scoped_release unlocked;
    nav_->flush();
  }
  py::dict solution(bool covariance_now) {
    return solution_dict(nav_->solution(covariance_now ? prenav::nav::CovarianceAt::kNow
                                                       : prenav::nav::CovarianceAt::kLastStep));
  }

 private:
  std::unique_ptr<prenav::nav::RelativeNavigator> nav_;
};

// ---- the renderer ---------------------------------------------------------------------------

class Renderer {
 public:
  Renderer(const std::string& model_path, const py::dict& camera, int downscale, int max_tiles) {
    prenav::render::RendererConfig c;
    c.camera = prenav::render::CameraIntrinsics{
        camera["fx_px"].cast<double>(), camera["fy_px"].cast<double>(),
        camera["cx_px"].cast<double>(), camera["cy_px"].cast<double>(),
        camera["width_px"].cast<int>(), camera["height_px"].cast<int>()};
    c.downscale = downscale;
    c.max_tiles = max_tiles;
    renderer_ =
        std::make_unique<prenav::render::BatchRenderer>(c, prenav::render::load_model(model_path));
  }
  // poses: (s_c [3], C_L_c [3x3]) pairs; the atlas, tile k in rows [k h, (k + 1) h).
  py::array_t<std::uint8_t> render(
      const std::vector<std::pair<Eigen::Vector3d, Eigen::Matrix3d>>& poses) {
    std::vector<prenav::geo::RelativePose> p;
    p.reserve(poses.size());
    for (const auto& [s, C] : poses) p.push_back(prenav::geo::RelativePose{s, C});
    if (p.empty() || static_cast<int>(p.size()) > renderer_->max_tiles()) {
      throw std::invalid_argument("render: 1 to max_tiles poses");
    }
    const prenav::render::Atlas& atlas = renderer_->render(p);
    const cv::Mat& m = atlas.image();
    py::array_t<std::uint8_t> a({m.rows, m.cols});
    for (int r = 0; r < m.rows; ++r) std::memcpy(a.mutable_data(r, 0), m.ptr(r), m.cols);
    return a;
  }

 private:
  std::unique_ptr<prenav::render::BatchRenderer> renderer_;
};

// ---- scenarios --------------------------------------------------------------------------

prenav::sim::Scenario scenario(const std::string& path, std::optional<int> runs,
                               std::optional<std::uint64_t> seed) {
  prenav::sim::Scenario s = prenav::sim::read_scenario(path, config_dirs());
  if (runs) s.runs = *runs;
  if (seed) s.seed = *seed;
  return s;
}

py::object run_scenario(const std::string& path, std::optional<int> runs,
                        std::optional<std::uint64_t> seed, int threads) {
  const prenav::sim::Scenario s = scenario(path, runs, seed);
  std::vector<int> indices(static_cast<std::size_t>(s.runs));
  for (int i = 0; i < s.runs; ++i) indices[static_cast<std::size_t>(i)] = i;
  nlohmann::json summary;
  {
    const py::gil_scoped_release unlocked;
    const prenav::sim::MonteCarlo mc(s);
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<prenav::eval::RunResult> results = mc.run_all(indices, threads);
    summary = prenav::eval::summarize(
        prenav::sim::ensemble_info(s), results,
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return to_python(summary);
}

py::dict record_dataset(const std::string& path, const std::string& out_dir, int run) {
  const prenav::sim::Scenario s = scenario(path, std::nullopt, std::nullopt);
  prenav::eval::RunResult r;
  {
    const py::gil_scoped_release unlocked;
    const prenav::sim::MonteCarlo mc(s);
    prenav::io::DatasetWriter w(out_dir, prenav::sim::imu_sensor_info(s),
                                prenav::sim::camera_sensor_info(s));
    r = mc.run(run, w);
    w.close();
  }
  std::vector<double> t;
  std::vector<Eigen::Vector3d> est;
  std::vector<std::string> status;
  for (const prenav::eval::RunSample& x : r.samples) {
    t.push_back(x.t_s);
    est.push_back(x.est_p_W_m);
    status.emplace_back(prenav::nav::outcome_name(x.status));
  }
  return py::dict("t_s"_a = t, "est_p_W_m"_a = est, "status"_a = status);
}

}  // namespace

PYBIND11_MODULE(prenav, m) {
  m.doc() = "prenav: vision-aided relative navigation by predictive rendering";
  py::class_<Dataset>(m, "Dataset", "A recorded dataset (ASL/EuRoC layout)")
      .def(py::init<const std::string&>(), "dir"_a)
      .def_property_readonly("initial_state", &Dataset::initial_state)
      .def("events", &Dataset::events,
           "IMU samples ('imu', t_s, dt_s, dtheta, dv) and frames ('frame', t_s, path) in time "
           "order")
      .def("read_frame", &Dataset::read_frame, "path"_a);
  py::class_<Navigator>(m, "Navigator", "The relative navigator (nav/navigator.hpp)")
      .def(py::init<const std::string&, const py::dict&>(), "config_path"_a, "initial_state"_a)
      .def("feed_imu", &Navigator::feed_imu, "t_s"_a, "dt_s"_a, "dtheta_ib_b"_a, "dv_ib_b"_a)
      .def("feed_frame", &Navigator::feed_frame, "t_s"_a, "frame"_a)
      .def("feed", &Navigator::feed, "event"_a, "dataset"_a)
      .def("flush", &Navigator::flush)
      .def("solution", &Navigator::solution, "covariance_now"_a = false);
  py::class_<Renderer>(m, "Renderer", "The batch renderer of a model (render/batch_renderer.hpp)")
      .def(py::init<const std::string&, const py::dict&, int, int>(), "model_path"_a, "camera"_a,
           "downscale"_a = 1, "max_tiles"_a = 64)
      .def("render", &Renderer::render, "poses"_a,
           "the atlas of (s_c, C_L_c) poses: tile k in rows [k h, (k + 1) h)");
  m.def("run_scenario", &run_scenario, "path"_a, "runs"_a = py::none(), "seed"_a = py::none(),
        "threads"_a = 1, "the ensemble summary of a scenario (summary.json as a dict)");
  m.def("record_dataset", &record_dataset, "path"_a, "out_dir"_a, "run"_a = 0,
        "record one run of a scenario as a dataset; returns its estimates");
}
