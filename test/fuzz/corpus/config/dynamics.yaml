trajectory:
  type: level_turn
  lat_deg: 39.8
  lon_deg: -84.0
  alt_m: 6000
  heading_deg: 90
  speed_m_per_s: 200
  bank_deg: 15
formation:
  mode: transition
  t_start_s: 10
  duration_s: 20
  from: precontact
  to: contact
  geometry: {boom_length_m: 12, boom_elevation_deg: 30}
