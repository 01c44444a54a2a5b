#include <prenav/dynamics/config.hpp>
#include <prenav/geo/units.hpp>

#include <fmt/format.h>

#include <cmath>
#include <string>

using prenav::geo::kDegToRad;

namespace prenav::dynamics {

LevelFlightConfig read_level_flight_config(const io::ConfigNode& node) {
  LevelFlightConfig c;
  const std::string type = node.get_choice("type", {"straight_level", "level_turn"});
  // The poles are excluded: a rhumb line spirals into them and the NED frame is singular.
  c.lat_rad = node.get_in_range("lat_deg", -89.0, 89.0) * kDegToRad;
  c.lon_rad = node.get_in_range("lon_deg", -180.0, 360.0) * kDegToRad;
  c.h_m = node.get_in_range("alt_m", -500.0, 30000.0);
  c.heading_rad = node.get_in_range("heading_deg", -360.0, 360.0) * kDegToRad;
  c.speed_m_per_s = node.get_in_range("speed_m_per_s", 1.0, 1000.0);
  if (type == "level_turn") {
    c.bank_rad = node.get_in_range("bank_deg", -75.0, 75.0) * kDegToRad;
    if (c.bank_rad == 0.0) node.fail("bank_deg", "a level_turn needs a nonzero bank angle");
  } else if (node.has("bank_deg")) {
    node.fail("bank_deg", "only a level_turn has a bank angle (type is straight_level)");
  }
  c.t0_s = node.get_double_or("t0_s", c.t0_s);
  c.duration_s = node.get_positive_or("duration_s", c.duration_s);
  node.finish();
  return c;
}

FormationConfig read_formation_config(const io::ConfigNode& node) {
  FormationConfig c;
  const FormationSchedule::Mode mode = node.get_enum("mode", kFormationModeNames);
  if (mode == FormationSchedule::Mode::kTransition) {
    const double t_start_s = node.get_double("t_start_s");
    const double duration_s = node.get_positive("duration_s");
    const FormationPosition from = node.get_enum("from", kFormationPositionNames);
    const FormationPosition to = node.get_enum("to", kFormationPositionNames);
    if (from == to) node.fail("to", "a transition must go to the other position (from == to)");
    c.schedule = FormationSchedule::transition(t_start_s, duration_s, from, to);
  } else {
    c.schedule = FormationSchedule::hold(mode == FormationSchedule::Mode::kContact
                                             ? FormationPosition::kContact
                                             : FormationPosition::kPrecontact);
  }
  if (node.has("geometry")) {
    const io::ConfigNode g = node.child("geometry");
    FormationGeometry& geo = c.geometry;
    c.boom_given = g.has("boom_pivot_L_m") || g.has("boom_length_m") || g.has("boom_elevation_deg");
    geo.boom_pivot_L_m = g.get_vec3_or("boom_pivot_L_m", geo.boom_pivot_L_m);
    geo.boom_length_m = g.get_positive_or("boom_length_m", geo.boom_length_m);
    geo.boom_elevation_rad =
        g.get_in_range_or("boom_elevation_deg", 0.0, 90.0, geo.boom_elevation_rad / kDegToRad) *
        kDegToRad;
    geo.receptacle_W_m = g.get_vec3_or("receptacle_W_m", geo.receptacle_W_m);
    geo.precontact_behind_m =
        g.get_in_range_or("precontact_behind_m", 0.0, 1000.0, geo.precontact_behind_m);
    geo.precontact_below_m =
        g.get_in_range_or("precontact_below_m", -100.0, 100.0, geo.precontact_below_m);
    g.finish();
  }
  node.finish();
  return c;
}

}  // namespace prenav::dynamics
