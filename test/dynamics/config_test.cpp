// Reading `trajectory` and `formation` mappings: values land in SI, and every mistake (unknown
// or misspelt key, bad choice, out-of-range value, a key that does not apply) is a ConfigError
// naming file, line and key path.
#include <prenav/dynamics/config.hpp>
#include <prenav/geo/units.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <string>

using prenav::geo::kDegToRad;

namespace prenav::dynamics {
namespace {

template <typename F>
io::ConfigError expect_error(F&& f) {
  try {
    f();
  } catch (const io::ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << "no ConfigError thrown";
  return io::ConfigError("", 0, "", "");
}

io::ConfigNode node(const std::string& text, const std::string& key) {
  return io::ConfigNode::load_string(text, "d.yaml").child(key);
}

TEST(DynamicsConfig, ReadsALevelTurnInSi) {
  const LevelFlightConfig c =
      read_level_flight_config(node("trajectory:\n"
                                    "  type: level_turn\n"
                                    "  lat_deg: 39.78\n"
                                    "  lon_deg: -84.05\n"
                                    "  alt_m: 7620\n"
                                    "  heading_deg: 90\n"
                                    "  speed_m_per_s: 210\n"
                                    "  bank_deg: 20\n"
                                    "  duration_s: 300\n",
                                    "trajectory"));
  EXPECT_DOUBLE_EQ(c.lat_rad, 39.78 * kDegToRad);
  EXPECT_DOUBLE_EQ(c.lon_rad, -84.05 * kDegToRad);
  EXPECT_DOUBLE_EQ(c.h_m, 7620.0);
  EXPECT_DOUBLE_EQ(c.heading_rad, 90.0 * kDegToRad);
  EXPECT_DOUBLE_EQ(c.speed_m_per_s, 210.0);
  EXPECT_DOUBLE_EQ(c.bank_rad, 20.0 * kDegToRad);
  EXPECT_DOUBLE_EQ(c.duration_s, 300.0);
  EXPECT_DOUBLE_EQ(c.t0_s, 0.0);
  EXPECT_NO_THROW(LevelFlight{c});
}

TEST(DynamicsConfig, StraightLevelHasNoBank) {
  const std::string base =
      "trajectory:\n"
      "  type: straight_level\n"
      "  lat_deg: 0\n"
      "  lon_deg: 0\n"
      "  alt_m: 1000\n"
      "  heading_deg: 0\n"
      "  speed_m_per_s: 100\n";
  EXPECT_DOUBLE_EQ(read_level_flight_config(node(base, "trajectory")).bank_rad, 0.0);
  const io::ConfigError e = expect_error(
      [&] { read_level_flight_config(node(base + "  bank_deg: 10\n", "trajectory")); });
  EXPECT_EQ(e.key(), "trajectory.bank_deg");
  EXPECT_EQ(e.line(), 8);
}

TEST(DynamicsConfig, MisspeltTrajectoryKeyIsRejectedWithASuggestion) {
  const io::ConfigError e = expect_error([] {
    read_level_flight_config(
        node("trajectory:\n"
             "  type: straight_level\n"
             "  lat_deg: 0\n"
             "  lon_deg: 0\n"
             "  alt_m: 1000\n"
             "  heading_deg: 0\n"
             "  speed_m_per_s: 100\n"
             "  duraton_s: 60\n",
             "trajectory"));
  });
  EXPECT_EQ(e.file(), "d.yaml");
  EXPECT_EQ(e.line(), 8);
  EXPECT_EQ(e.key(), "trajectory.duraton_s");
  EXPECT_NE(std::string(e.what()).find("duration_s"), std::string::npos) << e.what();
}

TEST(DynamicsConfig, BadTypeAndOutOfRangeValuesAreRejected) {
  const io::ConfigError type = expect_error(
      [] { read_level_flight_config(node("trajectory:\n  type: loop\n", "trajectory")); });
  EXPECT_EQ(type.key(), "trajectory.type");
  const io::ConfigError lat = expect_error([] {
    read_level_flight_config(
        node("trajectory:\n  type: straight_level\n  lat_deg: 95\n", "trajectory"));
  });
  EXPECT_EQ(lat.key(), "trajectory.lat_deg");
  EXPECT_EQ(lat.line(), 3);
}

TEST(DynamicsConfig, ReadsATransitionAndGeometry) {
  const FormationConfig c =
      read_formation_config(node("formation:\n"
                                 "  mode: transition\n"
                                 "  t_start_s: 10\n"
                                 "  duration_s: 25\n"
                                 "  from: precontact\n"
                                 "  to: contact\n"
                                 "  geometry:\n"
                                 "    boom_length_m: 14\n"
                                 "    boom_elevation_deg: 25\n"
                                 "    receptacle_W_m: [3, 0, -1]\n",
                                 "formation"));
  EXPECT_EQ(c.schedule.mode, FormationSchedule::Mode::kTransition);
  EXPECT_DOUBLE_EQ(c.schedule.t_start_s, 10.0);
  EXPECT_DOUBLE_EQ(c.schedule.duration_s, 25.0);
  EXPECT_EQ(c.schedule.from, FormationPosition::kPrecontact);
  EXPECT_EQ(c.schedule.to, FormationPosition::kContact);
  EXPECT_DOUBLE_EQ(c.geometry.boom_length_m, 14.0);
  EXPECT_DOUBLE_EQ(c.geometry.boom_elevation_rad, 25.0 * kDegToRad);
  EXPECT_EQ(c.geometry.receptacle_W_m, Eigen::Vector3d(3, 0, -1));
  // Untouched keys keep the KC-135R-like defaults.
  EXPECT_EQ(c.geometry.boom_pivot_L_m, FormationGeometry{}.boom_pivot_L_m);
}

TEST(DynamicsConfig, HoldModeReadsAndRejectsTransitionKeys) {
  const FormationConfig c =
      read_formation_config(node("formation:\n  mode: contact\n", "formation"));
  EXPECT_EQ(c.schedule.mode, FormationSchedule::Mode::kContact);
  // A hold has no start time: the key is unknown there, not silently ignored.
  const io::ConfigError e = expect_error([] {
    read_formation_config(node("formation:\n  mode: precontact\n  t_start_s: 3\n", "formation"));
  });
  EXPECT_EQ(e.key(), "formation.t_start_s");
  EXPECT_EQ(e.line(), 3);
}

TEST(DynamicsConfig, BadFormationKeysAreRejected) {
  const io::ConfigError geometry_key = expect_error([] {
    read_formation_config(
        node("formation:\n  mode: contact\n  geometry:\n    boom_lenght_m: 12\n", "formation"));
  });
  EXPECT_EQ(geometry_key.key(), "formation.geometry.boom_lenght_m");
  EXPECT_NE(std::string(geometry_key.what()).find("boom_length_m"), std::string::npos);
  const io::ConfigError same = expect_error([] {
    read_formation_config(
        node("formation:\n  mode: transition\n  t_start_s: 0\n  duration_s: 5\n"
             "  from: contact\n  to: contact\n",
             "formation"));
  });
  EXPECT_EQ(same.key(), "formation.to");
  const io::ConfigError duration = expect_error([] {
    read_formation_config(
        node("formation:\n  mode: transition\n  t_start_s: 0\n  duration_s: 0\n"
             "  from: contact\n  to: precontact\n",
             "formation"));
  });
  EXPECT_EQ(duration.key(), "formation.duration_s");
  const io::ConfigError mode = expect_error(
      [] { read_formation_config(node("formation:\n  mode: wingman\n", "formation")); });
  EXPECT_EQ(mode.key(), "formation.mode");
}

}  // namespace
}  // namespace prenav::dynamics
