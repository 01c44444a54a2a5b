// prenav.TruthRig (issue 22): the simulator's truth side for a loop that Python drives - the
// camera frames of the truth pipeline (sim/truth_frames.hpp, every effect of a scenario's
// `truth` block) for the true states of two aircraft that something else flies (a flight
// dynamics model), and the IMU error model (ins/imu_simulator.hpp) on ideal increments. The
// frame of a pair of states is made exactly as sim::MonteCarlo makes it: the relative pose
// through the run's true camera mount, then the scenario's jitter, blur and noise.
#include "truth_rig.hpp"

#include <prenav/filter/state.hpp>
#include <prenav/geo/earth.hpp>
#include <prenav/geo/rotation.hpp>
#include <prenav/ins/imu_simulator.hpp>
#include <prenav/io/data_paths.hpp>
#include <prenav/render/model.hpp>
#include <prenav/sim/monte_carlo.hpp>
#include <prenav/sim/scenario.hpp>
#include <prenav/sim/sensor_effects.hpp>
#include <prenav/sim/truth_frames.hpp>

#include <opencv2/imgproc.hpp>

#include <cstring>
#include <memory>
#include <optional>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <random>
#include <stdexcept>
#include <string>

namespace py = pybind11;
using namespace pybind11::literals;  // NOLINT(google-build-using-namespace): "name"_a

namespace {

using prenav::geo::Mat3;
using prenav::geo::Vec3;

class TruthRig {
 public:
  explicit TruthRig(const std::string& scenario_path)
      : s_(prenav::sim::read_scenario(scenario_path, prenav::io::config_dirs())) {
    if (s_.sensor != prenav::sim::SensorKind::kImage || !s_.image.truth.draws_frames()) {
      throw py::value_error("TruthRig: " + scenario_path +
                            ": needs sensor.type image with a truth block that draws frames "
                            "(sim/truth_frames.hpp)");
    }
    mesh_ = prenav::render::load_model(s_.image.truth_model_path);
    frames_ = std::make_unique<prenav::sim::TruthFrames>(s_.image.truth, s_.image.renderer, mesh_,
                                                         s_.formation.geometry);
  }

  // The run's draws (true camera, airframe, sensor; IMU errors) from `seed`.
  py::dict start_run(std::uint64_t seed, double t0_s) {
    std::mt19937_64 rng(seed);
    camera_ = frames_->start_run(rng, t0_s);
    mount_ = s_.filter.camera;
    mount_.C_W_c = camera_.rotation * s_.filter.camera.C_W_c;
    mount_.p_c_W_m = s_.filter.camera.p_c_W_m + camera_.lever_arm_error_W_m;
    imu_.emplace(s_.filter.imu, rng());
    sensor_rng_.seed(rng());
    started_ = true;
    return py::dict("C_W_c_true"_a = mount_.C_W_c, "p_c_W_true_m"_a = mount_.p_c_W_m,
                    "time_offset_s"_a = camera_.time_offset_s);
  }

  // The frame the true camera takes at t_s of the tanker (reference point p_L_e, attitude
  // C_L_e) from the receiver (IMU origin p_eb_e, attitude C_b_e); velocities carry both over
  // the camera's time offset.
  py::array_t<std::uint8_t> frame(double t_s, const Mat3& wing_C_b_e, const Vec3& wing_p_eb_e,
                                  const Vec3& wing_v_eb_e, const Mat3& lead_C_L_e,
                                  const Vec3& lead_p_L_e, const Vec3& lead_v_L_e) {
    require_started("frame");
    const double dt = camera_.time_offset_s;
    prenav::ins::NavState wing;
    wing.t_s = t_s + dt;
    wing.C_b_e = wing_C_b_e;
    wing.p_eb_e = wing_p_eb_e + dt * wing_v_eb_e;
    wing.v_eb_e = wing_v_eb_e;
    prenav::ins::NavState lead = wing;
    lead.C_b_e = lead_C_L_e;
    lead.p_eb_e = lead_p_L_e + dt * lead_v_L_e;
    lead.v_eb_e = lead_v_L_e;
    const prenav::filter::NominalState x = prenav::filter::nominal_from(wing, lead);
    prenav::geo::Vec6 jitter;
    for (int k = 0; k < 6; ++k) jitter(k) = s_.image.jitter.sigma(k) * normal_(sensor_rng_);
    const prenav::geo::RelativePose p = prenav::filter::relative_pose(x.wing, x.lead, mount_);
    const prenav::geo::Lla lla = prenav::geo::ecef_to_lla(x.wing.p_eb_e);
    const Mat3 C_W_n = prenav::geo::C_e_n(lla.lat_rad, lla.lon_rad) * x.wing.C_b_e;
    const Mat3 C_c_n = C_W_n * mount_.C_W_c.transpose();
    cv::Mat f;
    {
      const py::gil_scoped_release unlocked;  // the render takes tens of ms
      f = frames_->frame(wing.t_s, p.boxplus(jitter), C_c_n);
    }
    prenav::sim::apply_sensor_effects(f, s_.image, sensor_rng_);
    py::array_t<std::uint8_t> a({f.rows, f.cols});
    for (int r = 0; r < f.rows; ++r) std::memcpy(a.mutable_data(r, 0), f.ptr(r), f.cols);
    return a;
  }

  // The measured increments of one ideal IMU sample (the scenario's IMU error model).
  py::tuple corrupt_imu(double t_s, double dt_s, const Vec3& dtheta, const Vec3& dv) {
    require_started("corrupt_imu");
    const prenav::ins::ImuSample m = imu_->corrupt(prenav::ins::ImuSample{t_s, dt_s, dtheta, dv});
    return py::make_tuple(m.dtheta_ib_b, m.dv_ib_b);
  }

  // The truth airframe's triangles in the lead frame (N, 3, 3), leaving out the parts whose
  // name or material contains one of `exclude` (the boom touches the receiver by design).
  py::array_t<double> triangles_L(const std::vector<std::string>& exclude) const {
    std::vector<double> out;
    for (const prenav::render::MeshPart& part : mesh_.parts) {
      bool skip = false;
      for (const std::string& e : exclude) {
        skip = skip || part.name.find(e) != std::string::npos ||
               part.material.find(e) != std::string::npos;
      }
      if (skip) continue;
      for (std::uint32_t k = 0; k < part.index_count; ++k) {
        const Eigen::Vector3f& v = mesh_.positions_L[mesh_.indices[part.first_index + k]];
        out.insert(out.end(), {v.x(), v.y(), v.z()});
      }
    }
    const auto n = static_cast<py::ssize_t>(out.size() / 9);
    py::array_t<double> a({n, py::ssize_t{3}, py::ssize_t{3}});
    std::memcpy(a.mutable_data(), out.data(), out.size() * sizeof(double));
    return a;
  }

  py::dict info() const {
    const prenav::dynamics::FormationGeometry& g = s_.formation.geometry;
    return py::dict("name"_a = s_.name, "imu_interval_s"_a = s_.filter.imu.sample_interval_s,
                    "initial_covariance"_a = prenav::sim::initial_covariance(s_),
                    "p_c_W_m"_a = s_.filter.camera.p_c_W_m, "C_W_c"_a = s_.filter.camera.C_W_c,
                    "nozzle_L_m"_a = g.nozzle_L_m(), "receptacle_W_m"_a = g.receptacle_W_m,
                    "precontact_receptacle_L_m"_a =
                        g.receptacle_L_m(prenav::dynamics::FormationPosition::kPrecontact),
                    "contact_receptacle_L_m"_a =
                        g.receptacle_L_m(prenav::dynamics::FormationPosition::kContact));
  }

 private:
  void require_started(const char* what) const {
    if (!started_) throw std::logic_error(std::string(what) + ": call start_run() first");
  }
  prenav::sim::Scenario s_;
  prenav::render::Mesh mesh_;
  std::unique_ptr<prenav::sim::TruthFrames> frames_;
  prenav::sim::TrueCamera camera_;
  prenav::filter::CameraMount mount_;
  std::optional<prenav::ins::ImuSimulator> imu_;
  std::mt19937_64 sensor_rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  bool started_ = false;
};

}  // namespace

void bind_truth_rig(py::module_& m) {
  py::class_<TruthRig>(m, "TruthRig",
                       "Truth frames and IMU errors of a scenario for externally flown states")
      .def(py::init<const std::string&>(), "scenario_path"_a)
      .def("start_run", &TruthRig::start_run, "seed"_a, "t0_s"_a = 0.0)
      .def("frame", &TruthRig::frame, "t_s"_a, "wing_C_b_e"_a, "wing_p_eb_e_m"_a,
           "wing_v_eb_e_m_per_s"_a, "lead_C_L_e"_a, "lead_p_L_e_m"_a, "lead_v_L_e_m_per_s"_a)
      .def("corrupt_imu", &TruthRig::corrupt_imu, "t_s"_a, "dt_s"_a, "dtheta_ib_b"_a, "dv_ib_b"_a)
      .def("triangles_L", &TruthRig::triangles_L, "exclude"_a = std::vector<std::string>{})
      .def_property_readonly("info", &TruthRig::info);
}
