# Closed-loop approaches (issue 22): the receiver (JSBSim's F-16) flown by the formation
# controller of scripts/closed_loop/ on prenav's estimate, behind a tanker (JSBSim's MD11, the
# airliner the KC-10 boom tanker was built from, as the flying stand-in; the camera sees the
# KC-135R model) on its own autopilot. Read by scripts/closed_loop/config.py: every key is
# required and checked (file:line: key). Run: scripts/closed-loop.sh (README).
closed_loop:
  name: closed_loop_calm
  description: "straight and level, calm air, frames of the truth pipeline at 2 Hz"
  approaches: 50
  seed: 1
  duration_s: 95
  base_scenario: precontact_nav_realistic.yaml    # filter, IMU, camera, image update, truth frames
tanker:
  aircraft: MD11
  lat_deg: 39.78
  lon_deg: -84.05
  alt_m: 6100
  speed_m_per_s: 160
  heading_deg: 0
  turn_rate_deg_per_s: 0
  turn_start_s: 0
  turbulence: none           # calm air: the air of the thesis's lead model (3.9)-(3.14)
  cg_L_m: [-19.0, 0.0, 0.5]  # the tanker's CG in L (L's origin is the nose tip)
receiver:
  aircraft: f16
  box_min_W_m: [-9.0, -4.98, -3.3]   # F-16: 15.0 m long, 9.96 m span, 5.1 m high, about its CG
  box_max_W_m: [6.0, 4.98, 1.8]
camera:
  rate_hz: 2
  transport_delay_s: 0.03    # capture to the navigator
  processing_s: 0.25         # the image update's time: its result is applied this long after
approach:
  observation_from_nozzle_L_m: [-30.0, -15.0, 15.0]   # aft, left, low of the boom nozzle
  observation_dwell_s: 5
  join_speed_m_per_s: 1.5
  precontact_tolerance_m: 1.0
  precontact_dwell_s: 4
  closure_m_per_s: 0.6
  hold_s: 15
  disconnect_m_per_s: 1.0
  controller_rate_hz: 51.2   # every 5th step of the 256 Hz FDM
  initial_error_sigma_m: 1.0     # the relative-GPS hand-off before the GPS is lost, per axis
  initial_error_sigma_deg: 0.5
  frames_from: observation       # frames to the navigator from the start (or: precontact)
  gate: fault_free              # PL part the gates hold to the alert limits (or: protection_level)
  abort_after_s: 1.0            # a contact gate closed this long aborts to pre-contact
  join_alert_limit_m: 10.0      # the join from observation needs a radial PL under this
metrics:
  envelope_radius_m: 1.524   # Ross's 5 ft sphere about the contact point
  contact_min_s: 10
  safety_margin_m: 1.5
  separation_spacing_m: 0.5
  separation_exclude: [boom]  # the boom touches the receptacle by design
