#include <prenav/dynamics/config.hpp>

#include <fmt/format.h>

#include <cmath>
#include <string>

namespace prenav::dynamics {

namespace {

FormationPosition position_of(const io::ConfigNode& node, const std::string& key) {
  return node.get_choice(key, {"precontact", "contact"}) == "contact"
             ? FormationPosition::kContact
             : FormationPosition::kPrecontact;
}

// Optional numbers through get_double_or, so the key counts as valid for finish()'s
// "did you mean" even when absent.
double optional_positive(const io::ConfigNode& node, const std::string& key, double fallback) {
  const double x = node.get_double_or(key, fallback);
  if (!(x > 0.0) || !std::isfinite(x)) node.fail(key, fmt::format("must be > 0, got {}", x));
  return x;
}

double optional_in_range(const io::ConfigNode& node, const std::string& key, double fallback,
                         double lo, double hi) {
  const double x = node.get_double_or(key, fallback);
  if (!(x >= lo && x <= hi)) {
    node.fail(key, fmt::format("must be in [{}, {}], got {}", lo, hi, x));
  }
  return x;
}

}  // namespace

LevelFlightConfig read_level_flight_config(const io::ConfigNode& node) {
  LevelFlightConfig c;
  const std::string type = node.get_choice("type", {"straight_level", "level_turn"});
  // The poles are excluded: a rhumb line spirals into them and the NED frame is singular.
  c.lat_rad = node.get_in_range("lat_deg", -89.0, 89.0) * kRadPerDeg;
  c.lon_rad = node.get_in_range("lon_deg", -180.0, 360.0) * kRadPerDeg;
  c.h_m = node.get_in_range("alt_m", -500.0, 30000.0);
  c.heading_rad = node.get_in_range("heading_deg", -360.0, 360.0) * kRadPerDeg;
  c.speed_m_per_s = node.get_in_range("speed_m_per_s", 1.0, 1000.0);
  if (type == "level_turn") {
    c.bank_rad = node.get_in_range("bank_deg", -75.0, 75.0) * kRadPerDeg;
    if (c.bank_rad == 0.0) node.fail("bank_deg", "a level_turn needs a nonzero bank angle");
  } else if (node.has("bank_deg")) {
    node.fail("bank_deg", "only a level_turn has a bank angle (type is straight_level)");
  }
  c.t0_s = node.get_double_or("t0_s", c.t0_s);
  c.duration_s = optional_positive(node, "duration_s", c.duration_s);
  node.finish();
  return c;
}

FormationConfig read_formation_config(const io::ConfigNode& node) {
  FormationConfig c;
  const std::string mode = node.get_choice("mode", {"precontact", "contact", "transition"});
  if (mode == "transition") {
    const double t_start_s = node.get_double("t_start_s");
    const double duration_s = node.get_positive("duration_s");
    const FormationPosition from = position_of(node, "from");
    const FormationPosition to = position_of(node, "to");
    if (from == to) node.fail("to", "a transition must go to the other position (from == to)");
    c.schedule = FormationSchedule::transition(t_start_s, duration_s, from, to);
  } else {
    c.schedule = FormationSchedule::hold(mode == "contact" ? FormationPosition::kContact
                                                           : FormationPosition::kPrecontact);
  }
  if (node.has("geometry")) {
    const io::ConfigNode g = node.child("geometry");
    FormationGeometry& geo = c.geometry;
    // ConfigNode has no get_vec3_or: a misspelt vector key is still refused by finish(), just
    // without a suggestion.
    if (g.has("boom_pivot_L_m")) geo.boom_pivot_L_m = g.get_vec3("boom_pivot_L_m");
    geo.boom_length_m = optional_positive(g, "boom_length_m", geo.boom_length_m);
    geo.boom_elevation_rad =
        optional_in_range(g, "boom_elevation_deg", geo.boom_elevation_rad / kRadPerDeg, 0.0, 90.0) *
        kRadPerDeg;
    if (g.has("receptacle_W_m")) geo.receptacle_W_m = g.get_vec3("receptacle_W_m");
    geo.precontact_behind_m =
        optional_in_range(g, "precontact_behind_m", geo.precontact_behind_m, 0.0, 1000.0);
    geo.precontact_below_m =
        optional_in_range(g, "precontact_below_m", geo.precontact_below_m, -100.0, 100.0);
    g.finish();
  }
  node.finish();
  return c;
}

}  // namespace prenav::dynamics
