#pragma once
// Reading trajectory and formation configuration from YAML (io::ConfigNode). Degrees and feet
// stay at this edge; the structs hold SI.
//
//   trajectory:
//     type: straight_level        # or level_turn
//     lat_deg: 39.78              # start point, geodetic
//     lon_deg: -84.05
//     alt_m: 7620                 # height above the WGS-84 ellipsoid, held
//     heading_deg: 90             # true heading at t0_s
//     speed_m_per_s: 200          # ground speed (no wind)
//     bank_deg: 20                # level_turn only; > 0 turns right
//     t0_s: 0                     # optional (default 0)
//     duration_s: 3600            # optional (default 3600)
//
//   formation:
//     mode: transition            # precontact | contact | transition
//     t_start_s: 10               # transition only
//     duration_s: 20              # transition only
//     from: precontact            # transition only
//     to: contact                 # transition only
//     geometry:                   # optional; every key optional (FormationGeometry defaults;
//                                 # the boom keys default to the tanker model sidecar's)
//       boom_pivot_L_m: [-30.0, 0.0, 1.8]
//       boom_length_m: 12.0
//       boom_elevation_deg: 30
//       receptacle_W_m: [2.0, 0.0, -0.5]
//       precontact_behind_m: 15.24
//       precontact_below_m: 3.048
//
// Each reader finish()es the mappings it reads, so an unknown or misspelt key is an error.
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/io/config.hpp>

namespace prenav::dynamics {

/// The `trajectory` mapping.
LevelFlightConfig read_level_flight_config(const io::ConfigNode& trajectory);

struct FormationConfig {
  FormationGeometry geometry;
  FormationSchedule schedule;
  // Whether geometry gave any boom key (boom_pivot_L_m, boom_length_m, boom_elevation_deg):
  // where none is given the scenario takes the tanker model's (render::read_model_formation).
  bool boom_given = false;
};

/// The `formation` mapping.
FormationConfig read_formation_config(const io::ConfigNode& formation);

}  // namespace prenav::dynamics
