// prenav_ins_demo: free-inertial drift of the wing's INS in the pre-contact formation.
//
// The wing holds the pre-contact position behind a tanker flying straight and level; its IMU
// (each grade of Table 4.1) is simulated from the exact truth, mechanized from the true initial
// state with no aiding, and the navigation error is printed against time in the local NED
// frame. This is the inertial half of the thesis's figures 4.19 and 4.23.
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/geo/earth.hpp>
#include <prenav/geo/rotation.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/ins/imu_model.hpp>
#include <prenav/ins/imu_simulator.hpp>
#include <prenav/ins/strapdown.hpp>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cli.hpp"
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

using prenav::geo::kPi;
using prenav::geo::kRadToDeg;

namespace {

using prenav::geo::Vec3;

struct DriftRow {
  double t_s;
  Vec3 dp_n_m;        // position error, local NED
  Vec3 dv_n_m_per_s;  // velocity error, local NED
  Vec3 datt_deg;      // roll, pitch, yaw error
};

// Navigation error of `est` against `truth`, resolved in the truth's local NED frame.
DriftRow drift(const prenav::ins::NavState& est, const prenav::dynamics::BodyTruth& truth) {
  const prenav::geo::Lla lla = prenav::geo::ecef_to_lla(truth.p_eb_e);
  const prenav::geo::Mat3 C_e_n = prenav::geo::C_e_n(lla.lat_rad, lla.lon_rad);
  const Vec3 rpy_est = prenav::geo::dcm_to_euler(C_e_n * est.C_b_e);
  const Vec3 rpy_true = prenav::geo::dcm_to_euler(C_e_n * truth.C_b_e);
  Vec3 datt = rpy_est - rpy_true;
  datt.z() = std::remainder(datt.z(), 2.0 * kPi);
  return DriftRow{truth.t_s, C_e_n * (est.p_eb_e - truth.p_eb_e),
                  C_e_n * (est.v_eb_e - truth.v_eb_e), datt * kRadToDeg};
}

// Fly the wing for duration_s with one IMU grade; one row every print_every_s.
std::vector<DriftRow> fly(const prenav::dynamics::Trajectory& wing,
                          const prenav::ins::ImuErrorModel& imu, std::uint64_t seed,
                          double duration_s, double print_every_s) {
  prenav::ins::ImuSimulator simulator(imu, seed);
  prenav::ins::Strapdown ins(wing.at(0.0).nav_state());
  const double dt_s = imu.sample_interval_s;
  const auto steps = static_cast<long>(std::llround(duration_s / dt_s));
  const auto print_stride = std::max<long>(1, std::lround(print_every_s / dt_s));
  std::vector<DriftRow> rows{drift(ins.state(), wing.at(0.0))};
  for (long k = 1; k <= steps; ++k) {
    const double t_s = static_cast<double>(k) * dt_s;
    ins.step(simulator.corrupt(prenav::dynamics::ideal_imu(wing, t_s, dt_s)));
    if (k % print_stride == 0 || (k == steps && rows.back().t_s < t_s - 0.5 * print_every_s)) {
      rows.push_back(drift(ins.state(), wing.at(t_s)));
    }
  }
  return rows;
}

void print_table(const std::string& title, const std::vector<DriftRow>& rows) {
  fmt::print("\n{}\n", title);
  fmt::print("{:>6} | {:>9} {:>9} {:>9} | {:>8} {:>8} {:>8} | {:>8} {:>8} {:>8}\n", "t [s]",
             "dN [m]", "dE [m]", "dD [m]", "dvN[m/s]", "dvE[m/s]", "dvD[m/s]", "roll[deg]", "pitch",
             "yaw");
  for (const DriftRow& r : rows) {
    fmt::print(
        "{:6.1f} | {:9.4f} {:9.4f} {:9.4f} | {:8.5f} {:8.5f} {:8.5f} | {:8.5f} {:8.5f} "
        "{:8.5f}\n",
        r.t_s, r.dp_n_m.x(), r.dp_n_m.y(), r.dp_n_m.z(), r.dv_n_m_per_s.x(), r.dv_n_m_per_s.y(),
        r.dv_n_m_per_s.z(), r.datt_deg.x(), r.datt_deg.y(), r.datt_deg.z());
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Free-inertial drift of the wing INS at pre-contact, for each IMU grade"};
  double duration_s = 60.0;
  double print_every_s = 10.0;
  std::uint64_t seed = 1;
  std::vector<std::string> grades{"h764g", "hg1700"};
  std::string config_dir = PRENAV_SOURCE_DIR "/config";
  app.add_option("--duration", duration_s, "flight time [s]")->check(CLI::Range(1.0, 3000.0));
  app.add_option("--every", print_every_s, "print interval [s]")
      ->check(prenav::apps::positive_number());
  app.add_option("--seed", seed, "random seed of the IMU errors");
  app.add_option("--grades", grades, "IMU presets (names in config/imu or paths)");
  app.add_option("--config-dir", config_dir, "folder holding imu/<name>.yaml");
  if (const auto status = prenav::apps::parse_arguments(app, argc, argv)) return *status;

  // Bad input (a preset that is not found or does not validate) exits kBadInput; a failure
  // of the run itself exits 1.
  std::vector<prenav::ins::ImuErrorModel> imus;
  try {
    for (const std::string& grade : grades) {
      imus.push_back(prenav::ins::load_imu_preset(
          prenav::ins::find_imu_preset(grade, {config_dir, PRENAV_CONFIG_INSTALL_DIR})));
    }
  } catch (const std::exception& e) {
    fmt::print(stderr, "prenav_ins_demo: {}\n", e.what());
    return prenav::apps::kBadInput;
  }

  try {
    // Truth: tanker straight and level, the wing at pre-contact behind it.
    const auto lead =
        std::make_shared<prenav::dynamics::LevelFlight>(prenav::dynamics::LevelFlightConfig{});
    const prenav::dynamics::Formation wing(lead, prenav::dynamics::FormationGeometry{},
                                           prenav::dynamics::FormationSchedule::hold(
                                               prenav::dynamics::FormationPosition::kPrecontact));

    fmt::print(
        "prenav_ins_demo: wing INS free-inertial error at pre-contact, straight and level,\n"
        "{:.0f} s, true initial state, seed {} (estimate minus truth, local NED)\n",
        duration_s, seed);
    for (const prenav::ins::ImuErrorModel& imu : imus) {
      print_table(fmt::format("{} ({:.1f} Hz)", imu.name, 1.0 / imu.sample_interval_s),
                  fly(wing, imu, seed, duration_s, print_every_s));
    }
  } catch (const std::exception& e) {
    fmt::print(stderr, "prenav_ins_demo: {}\n", e.what());
    return 1;
  }
  return 0;
}
