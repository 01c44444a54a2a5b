// Python bindings (pybind11): the navigator, the renderer and the scenario runner, with NumPy
// arrays for frames, poses and covariances. The extension prenav._prenav of the package
// `prenav` (src/python/prenav/: __init__.py re-exports it, _prenav.pyi types it): built by the
// project's CMake into build/python/prenav/ and by pyproject.toml (scikit-build-core) into a
// wheel; README shows a replay in five lines.
#include <prenav/eval/summary.hpp>
#include <prenav/io/config.hpp>
#include <prenav/io/data_paths.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/io/dataset_writer.hpp>
#include <prenav/nav/navigator.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/render/model.hpp>
#include <prenav/sim/monte_carlo.hpp>
#include <prenav/sim/scenario.hpp>

#include "truth_rig.hpp"
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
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

using prenav::io::config_dirs;

// ---- errors and argument checks ---------------------------------------------------------------

// Raise a Python exception of `type` (TypeError, ValueError, ...) with `message`.
[[noreturn]] void raise(PyObject* type, const std::string& message) {
  PyErr_SetString(type, message.c_str());
  throw py::error_already_set();
}

std::string type_name(const py::handle& o) { return Py_TYPE(o.ptr())->tp_name; }

std::string shape_of(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t k = 0; k < a.ndim(); ++k) {
    s += (k > 0 ? ", " : "") + std::to_string(a.shape(k));
  }
  return s + (a.ndim() == 1 ? ",)" : ")");
}

// d[key] as T; a missing key is a ValueError, a value of another type a TypeError, both naming
// `what`['key'] and what was expected.
template <typename T>
T field(const py::dict& d, const char* key, const std::string& what, const char* expected) {
  if (!d.contains(key)) raise(PyExc_ValueError, what + ": missing key '" + key + "'");
  const py::object v = d[key];
  try {
    return v.cast<T>();
  } catch (const py::cast_error&) {
    raise(PyExc_TypeError,
          what + "['" + key + "'] must be " + expected + ", got " + type_name(v) +
              (py::isinstance<py::array>(v) ? " of shape " + shape_of(v.cast<py::array>())
                                            : std::string()));
  }
}

// A Python number (not a bool, not a string) as YAML text, for the config readers' checks.
std::string yaml_number(const py::handle& v, const std::string& name) {
  if (py::isinstance<py::bool_>(v) || py::isinstance<py::str>(v) || py::isinstance<py::bytes>(v) ||
      PyNumber_Check(v.ptr()) == 0 || PyComplex_Check(v.ptr()) != 0) {
    raise(PyExc_TypeError, name + " must be a number, got " + type_name(v));
  }
  double x = 0.0;
  try {
    x = v.cast<double>();  // a numpy array of several values is a "number" that does not cast
  } catch (const py::cast_error&) {
    raise(PyExc_TypeError, name + " must be a number, got " + type_name(v));
  }
  if (std::isnan(x)) return ".nan";
  if (std::isinf(x)) return x > 0.0 ? ".inf" : "-.inf";
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", x);
  return text;
}

// A Python integer (int, numpy integer; not a bool, not a float) as YAML text.
std::string yaml_integer(const py::handle& v, const std::string& name) {
  if (py::isinstance<py::bool_>(v) || PyIndex_Check(v.ptr()) == 0) {
    raise(PyExc_TypeError, name + " must be an integer, got " + type_name(v));
  }
  return py::str(py::reinterpret_steal<py::object>(PyNumber_Index(v.ptr())));
}

// A ConfigError of text made from Python arguments, as a ValueError naming the argument
// ("<what>: camera.fx_px: must be > 0, got -1"): the file:line prefix means nothing here.
[[noreturn]] void raise_config_error(const prenav::io::ConfigError& e, const std::string& what) {
  const std::string message = e.what();
  const std::string key = e.key() + ": ";
  const std::size_t at = e.key().empty() ? std::string::npos : message.find(key);
  raise(PyExc_ValueError,
        what + ": " + (at == std::string::npos ? message : key + message.substr(at + key.size())));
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

// The values are checked by nav::RelativeNavigator (finite, a rotation, a covariance); here
// only their presence and types.
prenav::filter::NominalState nominal_of(const py::dict& d) {
  const std::string what = "initial_state";
  const char* v3 = "a 3-vector";
  prenav::filter::NominalState x;
  x.wing.t_s = field<double>(d, "t_s", what, "a number");
  x.wing.C_b_e = field<Eigen::Matrix3d>(d, "wing_C_b_e", what, "a 3x3 matrix");
  x.wing.v_eb_e = field<Eigen::Vector3d>(d, "wing_v_eb_e_m_per_s", what, v3);
  x.wing.p_eb_e = field<Eigen::Vector3d>(d, "wing_p_eb_e_m", what, v3);
  if (d.contains("wing_accel_bias_m_per_s2"))
    x.accel_bias_b = field<Eigen::Vector3d>(d, "wing_accel_bias_m_per_s2", what, v3);
  if (d.contains("wing_gyro_bias_rad_per_s"))
    x.gyro_bias_b = field<Eigen::Vector3d>(d, "wing_gyro_bias_rad_per_s", what, v3);
  x.lead.t_s = x.wing.t_s;
  x.lead.p_L_e = field<Eigen::Vector3d>(d, "lead_p_L_e_m", what, v3);
  x.lead.v_L_L = field<Eigen::Vector3d>(d, "lead_v_L_L_m_per_s", what, v3);
  x.lead.rpy_rad = field<Eigen::Vector3d>(d, "lead_rpy_rad", what, v3);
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
  // An image file of the dataset (or any 8 or 16-bit gray image): a missing file is a
  // FileNotFoundError, one that cannot be decoded a ValueError, both naming the file.
  py::array_t<std::uint8_t> read_frame(const std::string& path) const {
    prenav::io::ImageRecord record;
    record.path = path;
    prenav::io::DataIssue issue;
    cv::Mat m = prenav::io::read_image(record, path, cv::Size(), &issue);
    if (m.empty()) {
      // issue.message is "<path>: <what is wrong>" (issue.text() would put a CSV line first).
      raise(issue.kind == "missing_file" ? PyExc_FileNotFoundError : PyExc_ValueError,
            "read_frame: " + issue.message);
    }
    if (m.type() != CV_8UC1) m.convertTo(m, CV_8U);
    py::array_t<std::uint8_t> a({m.rows, m.cols});
    for (int r = 0; r < m.rows; ++r) std::memcpy(a.mutable_data(r, 0), m.ptr(r), m.cols);
    return a;
  }
};

// ---- the navigator --------------------------------------------------------------------------

// A frame: a 2-D uint8 array (rows, columns) of `size` (when not empty), as a C-contiguous array
// (a copy when it is not one). Anything else is refused, never converted: a float frame on the
// 0..1 scale would become zeros.
using Frame = py::array_t<std::uint8_t, py::array::c_style>;
Frame frame_of(const py::object& f, const cv::Size& size) {
  if (!py::isinstance<py::array>(f)) {
    raise(PyExc_TypeError,
          "feed_frame: frame must be a numpy.ndarray of dtype uint8, got " + type_name(f));
  }
  const py::array a = f.cast<py::array>();
  if (!py::array_t<std::uint8_t>::check_(a)) {
    raise(PyExc_TypeError, "feed_frame: frame must have dtype uint8 (8-bit gray), got " +
                               std::string(py::str(a.dtype())) +
                               " (convert it explicitly, e.g. "
                               "np.clip(np.rint(frame * 255), 0, 255).astype(np.uint8) for 0..1)");
  }
  if (a.ndim() != 2) {
    raise(PyExc_ValueError,
          "feed_frame: frame must be 2-D (rows, columns), got shape " + shape_of(a));
  }
  if (!size.empty() && (a.shape(0) != size.height || a.shape(1) != size.width)) {
    raise(PyExc_ValueError, "feed_frame: frame has shape " + shape_of(a) +
                                ", the camera's frames are (" + std::to_string(size.height) + ", " +
                                std::to_string(size.width) + ")");
  }
  return Frame::ensure(a);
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
  return py::dict(
      "t_s"_a = s.t_s, "covariance_t_s"_a = s.covariance_t_s, "p_LW_W_m"_a = s.relative.p_LW_W_m,
      "C_L_W"_a = s.relative.C_L_W, "cov_W"_a = s.relative.cov_W,
      "p_LW_n_m"_a = s.relative.p_LW_n_m, "C_L_n"_a = s.relative.C_L_n,
      "cov_n"_a = s.relative.cov_n, "s_c_m"_a = s.camera.s_c, "C_L_c"_a = s.camera.C_L_c,
      "cov_c"_a = s.cov_camera, "v_L_L_m_per_s"_a = s.v_L_L_m_per_s,
      "v_LW_W_m_per_s"_a = s.v_LW_W_m_per_s, "health"_a = health,
      "integrity"_a = py::dict(
          "pl_W_m"_a = s.integrity.pl.position_W_m, "pl_radial_m"_a = s.integrity.pl.radial_m,
          "pl_attitude_deg"_a = s.integrity.pl.attitude_W_deg,
          "phase"_a = prenav::io::name_of(prenav::nav::kPhaseNames, s.integrity.phase),
          "alert_limit_m"_a = s.integrity.alert_limit_m, "alert"_a = s.integrity.alert));
}

class Navigator {
 public:
  Navigator() = default;
  Navigator(const std::string& config_path, const py::dict& initial_state) {
    const prenav::nav::NavigatorConfig c =
        prenav::nav::read_navigator_config(config_path, config_dirs());
    start(c, initial_state);
  }
  // The navigator of a scenario (sim::navigator_config: its filter, camera and image update),
  // in `mode`: what a closed loop flies on (scripts/closed_loop/).
  static Navigator for_scenario(const std::string& scenario_path, const py::dict& initial_state,
                                const std::string& mode) {
    const auto m = prenav::io::value_of(prenav::nav::kWorkerModeNames, mode);
    if (!m) {
      throw py::value_error(
          "Navigator.for_scenario: mode must be 'thread' or 'synchronous', got '" + mode + "'");
    }
    prenav::nav::NavigatorConfig c =
        prenav::sim::navigator_config(prenav::sim::read_scenario(scenario_path, config_dirs()));
    c.mode = *m;
    Navigator n;
    n.start(c, initial_state);
    return n;
  }
  void start(const prenav::nav::NavigatorConfig& c, const py::dict& initial_state) {
    const prenav::filter::NominalState x = nominal_of(initial_state);
    const prenav::filter::Mat24 P0 =
        initial_state.contains("covariance")
            ? field<prenav::filter::Mat24>(initial_state, "covariance", "initial_state",
                                           "a 24x24 matrix")
            : c.filter.initial_covariance();
    // A bad state or covariance: std::invalid_argument, which pybind11 raises as ValueError.
    nav_ = std::make_unique<prenav::nav::RelativeNavigator>(c, x, P0);
    if (c.has_image) {
      frame_size_ = cv::Size(c.image.renderer.camera.width, c.image.renderer.camera.height);
    }
  }
  std::string feed_imu(double t_s, double dt_s, const Eigen::Vector3d& dtheta,
                       const Eigen::Vector3d& dv) {
    return prenav::io::name_of(prenav::nav::kImuStatusNames,
                               nav_->feed_imu(prenav::ins::ImuSample{t_s, dt_s, dtheta, dv}));
  }
  std::string feed_frame(double t_s, const py::object& frame) {
    const Frame f = frame_of(frame, frame_size_);
    const std::uint8_t* pixels = f.data();
    const auto rows = static_cast<int>(f.shape(0));
    const auto columns = static_cast<int>(f.shape(1));
    const py::gil_scoped_release unlocked;
    // The raw-buffer overload copies the pixels before it returns (kThread keeps no view).
    return prenav::nav::outcome_name(
        nav_->feed_frame(t_s, pixels, columns, rows, static_cast<std::size_t>(columns)).outcome);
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
  void set_phase(const std::string& phase) {
    const auto p = prenav::io::value_of(prenav::nav::kPhaseNames, phase);
    if (!p)
      throw py::value_error("set_phase: phase must be 'precontact' or 'contact', got '" + phase +
                            "'");
    nav_->set_phase(*p);
  }

 private:
  std::unique_ptr<prenav::nav::RelativeNavigator> nav_;
  cv::Size frame_size_;  // the camera's (empty without an image configuration)
};

// ---- the renderer ---------------------------------------------------------------------------

class Renderer {
 public:
  // The arguments pass the checks of a renderer config file (RendererConfig::from_config with
  // CameraIntrinsics::from_config): they are written as one and read back.
  Renderer(const std::string& model_path, const py::dict& camera, int downscale, int max_tiles) {
    std::string text = "camera:\n";
    for (const auto& [k, v] : camera) {
      if (!py::isinstance<py::str>(k)) {
        raise(PyExc_TypeError, "Renderer: camera keys are strings, got " + type_name(k));
      }
      const std::string key = k.cast<std::string>();
      const std::string name = "camera['" + key + "']";
      std::string value;
      if (key == "fx_px" || key == "fy_px" || key == "cx_px" || key == "cy_px") {
        value = yaml_number(v, name);
      } else if (key == "width_px" || key == "height_px") {
        value = yaml_integer(v, name);
      } else if (key == "distortion_model") {
        if (!py::isinstance<py::str>(v)) {
          raise(PyExc_TypeError, name + " must be a string, got " + type_name(v));
        }
        value = nlohmann::json(v.cast<std::string>()).dump();  // a YAML double-quoted scalar
      } else if (key == "distortion_coefficients") {
        if (!py::isinstance<py::sequence>(v) && !py::isinstance<py::array>(v)) {
          raise(PyExc_TypeError, name + " must be a sequence of 4 numbers, got " + type_name(v));
        }
        value = "[";
        std::size_t n = 0;
        for (const py::handle x : py::reinterpret_borrow<py::iterable>(v)) {
          value += (n > 0 ? ", " : "") + yaml_number(x, name + "[" + std::to_string(n) + "]");
          ++n;
        }
        value += "]";
      } else {
        raise(PyExc_ValueError, "Renderer: unknown camera key '" + key +
                                    "' (fx_px, fy_px, cx_px, cy_px, width_px, height_px, "
                                    "distortion_model, distortion_coefficients)");
      }
      text += "  " + key + ": " + value + "\n";
    }
    text += "downscale: " + std::to_string(downscale) +
            "\nmax_tiles: " + std::to_string(max_tiles) + "\n";
    prenav::render::RendererConfig c;
    try {
      c = prenav::render::RendererConfig::from_config(
          prenav::io::ConfigNode::load_string(text, "Renderer"));
    } catch (const prenav::io::ConfigError& e) {
      raise_config_error(e, "Renderer");
    }
    renderer_ =
        std::make_unique<prenav::render::BatchRenderer>(c, prenav::render::load_model(model_path));
  }
  // poses: (s_c [3], C_L_c [3x3]) pairs; the atlas, tile k in rows [k h, (k + 1) h).
  py::array_t<std::uint8_t> render(
      const std::vector<std::pair<Eigen::Vector3d, Eigen::Matrix3d>>& poses) {
    if (poses.empty() || static_cast<int>(poses.size()) > renderer_->max_tiles()) {
      raise(PyExc_ValueError, "render: " + std::to_string(poses.size()) + " poses, need 1 to " +
                                  std::to_string(renderer_->max_tiles()) + " (max_tiles)");
    }
    std::vector<prenav::geo::RelativePose> p;
    p.reserve(poses.size());
    for (std::size_t k = 0; k < poses.size(); ++k) {
      const auto& [s, C] = poses[k];
      const std::string which = "render: poses[" + std::to_string(k) + "]";
      if (!s.allFinite() || !C.allFinite()) {
        raise(PyExc_ValueError, which + " is not finite (s_c or C_L_c holds a NaN or an inf)");
      }
      // A rotation to the rounding of a float32 copy (which an orthonormalised DCM passes).
      const double off = (C.transpose() * C - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
      if (off > 1e-6 || C.determinant() < 0.0) {
        raise(PyExc_ValueError, which + ": C_L_c is not a rotation (|C^T C - I| up to " +
                                    std::to_string(off) + ", det " +
                                    std::to_string(C.determinant()) + ")");
      }
      p.push_back(prenav::geo::RelativePose{s, C});
    }
    const prenav::render::Atlas& atlas = renderer_->render(p);
    const cv::Mat& m = atlas.image();
    // A copy: the atlas is the renderer's buffer, overwritten by the next render().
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
  if (runs && *runs < 1) {
    raise(PyExc_ValueError, "run_scenario: runs must be >= 1, got " + std::to_string(*runs));
  }
  prenav::sim::Scenario s = prenav::sim::read_scenario(path, config_dirs());
  if (runs) s.runs = *runs;
  if (seed) s.seed = *seed;
  return s;
}

// Call `work` on a thread of its own while this one, the interpreter's, checks for signals
// every 0.1 s (PyErr_CheckSignals: the Python handlers, KeyboardInterrupt for Ctrl-C). When one
// raises, `interrupt` is set (MonteCarlo::run_all then starts no further run and abandons those
// in flight at their next epoch, as prenav_sim does on SIGINT), the thread is joined and the
// exception propagates. An exception of `work` is rethrown here.
void run_interruptibly(const std::function<void()>& work, std::atomic<bool>& interrupt) {
  std::mutex mutex;
  std::condition_variable done_cv;
  bool done = false;
  bool signalled = false;
  std::exception_ptr error;
  {
    const py::gil_scoped_release unlocked;
    std::thread worker([&] {
      try {
        work();
      } catch (...) {
        error = std::current_exception();
      }
      const std::lock_guard<std::mutex> lock(mutex);
      done = true;
      done_cv.notify_all();
    });
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mutex);
        if (done_cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return done; })) break;
      }
      if (!signalled) {
        const py::gil_scoped_acquire locked;
        if (PyErr_CheckSignals() != 0) {  // the handler's exception is now set
          signalled = true;
          interrupt.store(true);
        }
      }
    }
    worker.join();
  }
  if (signalled) throw py::error_already_set();
  if (error) std::rethrow_exception(error);
}

py::object run_scenario(const std::string& path, std::optional<int> runs,
                        std::optional<std::uint64_t> seed, int threads) {
  if (threads < 1) {
    raise(PyExc_ValueError, "run_scenario: threads must be >= 1, got " + std::to_string(threads));
  }
  const prenav::sim::Scenario s = scenario(path, runs, seed);
  std::vector<int> indices(static_cast<std::size_t>(s.runs));
  for (int i = 0; i < s.runs; ++i) indices[static_cast<std::size_t>(i)] = i;
  nlohmann::json summary;
  std::atomic<bool> interrupt{false};
  run_interruptibly(
      [&] {
        const prenav::sim::MonteCarlo mc(s);
        const auto t0 = std::chrono::steady_clock::now();
        const std::vector<prenav::eval::RunResult> results =
            mc.run_all(indices, threads, {}, &interrupt);
        if (interrupt.load()) return;  // the caller raises the signal handler's exception
        summary = prenav::eval::summarize(
            prenav::sim::ensemble_info(s), results,
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      },
      interrupt);
  return to_python(summary);
}

py::dict record_dataset(const std::string& path, const std::string& out_dir, int run) {
  if (run < 0)
    raise(PyExc_ValueError, "record_dataset: run must be >= 0, got " + std::to_string(run));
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

// pybind11 before 2.12 reads NumPy's C structures as NumPy 1 lays them out: under NumPy 2 the
// first array crosses the boundary and the interpreter crashes. Refuse such a pairing at import,
// before any NumPy object is touched, saying what to do.
#define PRENAV_PYBIND11_VERSION             \
  PYBIND11_TOSTRING(PYBIND11_VERSION_MAJOR) \
  "." PYBIND11_TOSTRING(PYBIND11_VERSION_MINOR) "." PYBIND11_TOSTRING(PYBIND11_VERSION_PATCH)

void check_numpy_abi() {
#if PYBIND11_VERSION_MAJOR < 2 || (PYBIND11_VERSION_MAJOR == 2 && PYBIND11_VERSION_MINOR < 12)
  const py::module_ numpy = py::module_::import("numpy");
  const std::string version = py::str(numpy.attr("__version__"));
  if (std::atoi(version.c_str()) >= 2) {
    raise(PyExc_ImportError,
          "prenav: this build of the module was compiled with pybind11 " PRENAV_PYBIND11_VERSION
          ", which supports NumPy 1 only, and NumPy " +
              version + " is installed (" + std::string(py::str(numpy.attr("__file__"))) +
              "). Install prenav into this environment from its source tree with `pip install .` "
              "(built with pybind11 >= 2.12 from PyPI: NumPy 1 and 2), or use NumPy < 2 here.");
  }
#endif
}

}  // namespace

PYBIND11_MODULE(_prenav, m) {
  check_numpy_abi();
  m.doc() = "prenav: vision-aided relative navigation by predictive rendering";
  m.attr("__version__") = PRENAV_VERSION;
  m.attr("pybind11_version") = PRENAV_PYBIND11_VERSION;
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
      .def("feed_frame", &Navigator::feed_frame, "t_s"_a, "frame"_a,
           "a 2-D uint8 frame of the camera's size (nothing else is converted)")
      .def("feed", &Navigator::feed, "event"_a, "dataset"_a)
      .def("flush", &Navigator::flush)
      .def("solution", &Navigator::solution, "covariance_now"_a = false)
      .def("set_phase", &Navigator::set_phase, "phase"_a)
      .def_static("for_scenario", &Navigator::for_scenario, "scenario_path"_a, "initial_state"_a,
                  "mode"_a = "thread",
                  "the navigator of a scenario (its filter, camera and image update) in a mode");
  py::class_<Renderer>(m, "Renderer", "The batch renderer of a model (render/batch_renderer.hpp)")
      .def(py::init<const std::string&, const py::dict&, int, int>(), "model_path"_a, "camera"_a,
           "downscale"_a = 1, "max_tiles"_a = 64)
      .def("render", &Renderer::render, "poses"_a,
           "the atlas of (s_c, C_L_c) poses: tile k in rows [k h, (k + 1) h)");
  bind_truth_rig(m);
  m.def("run_scenario", &run_scenario, "path"_a, "runs"_a = py::none(), "seed"_a = py::none(),
        "threads"_a = 1, "the ensemble summary of a scenario (summary.json as a dict)");
  m.def("record_dataset", &record_dataset, "path"_a, "out_dir"_a, "run"_a = 0,
        "record one run of a scenario as a dataset; returns its estimates");
  // Where this copy looks for presets and shaders (io/data_paths.hpp), first first: a check of
  // an installed package's layout (scripts/python-wheel-test.sh), not public API.
  m.def("_data_dirs", [] {
    return py::dict("config"_a = prenav::io::config_dirs(),
                    "shaders"_a = prenav::io::shader_dirs(""));
  });
}
