# config/scenarios/precontact_nav.yaml as it was at afc93f4, with its model frozen beside it:
# the parity test's input (test/sim/parity_test.cpp).
# Thesis section 4.2 Monte Carlo scenario; see include/prenav/sim/scenario.hpp for every key.
# Thesis 4.2.1.1 (figures 4.19-4.22).
scenario:
  name: precontact_nav
  description: "pre-contact, straight and level, H764-G, image update 1 Hz"
  duration_s: 60
  runs: 30
  seed: 1
trajectory:
  type: straight_level
  lat_deg: 39.78
  lon_deg: -84.05
  alt_m: 7620
  heading_deg: 0          # northward, as in the thesis (East errors show in wing y)
  speed_m_per_s: 200
  duration_s: 62
formation:
  mode: precontact
  geometry:   # FormationGeometry's defaults, the boom this run was recorded with: its frozen
    boom_pivot_L_m: [-30.0, 0.0, 1.8]   # sidecar has no boom keys, and a scenario whose
    boom_length_m: 12.0                 # formation comes from such a model is refused
    boom_elevation_deg: 30.0
filter:
  filter_rate_hz: 10
  imu_preset: h764g
  camera:
    lever_arm_W_m: [5.0, 0.0, 0.3]
    boresight_rpy_deg: [0.0, 28.0, 0.0]
  lead_model:
    vx_ref_m_per_s: 0
    tau_vx_s: 60
    sigma_vx_m_per_s: 0.5
    psd_vy_m2_per_s3: 2.5e-3
    psd_vz_m2_per_s3: 2.5e-3
    tau_roll_s: 10
    sigma_roll_deg: 0.5
    tau_pitch_s: 10
    sigma_pitch_deg: 0.3
    g_m_per_s2: 9.80665
  initial_uncertainty:      # Table 4.2
    position_m: 5.0
    velocity_m_per_s: 0.1
    roll_pitch_deg: 1.0
    heading_deg: 5.0
sensor:
  type: image
  rate_hz: 1
  synthetic:                # used when type is synthetic
    sigma_position_m: [0.05, 0.05, 0.1]
    sigma_attitude_deg: [0.1, 0.1, 0.1]
  image:
    model: kc135r_jig.yaml
    renderer:
      camera:               # 320x256 LWIR imager, 50 deg horizontal field of view
        fx_px: 343.1
        fy_px: 343.1
        cx_px: 159.5
        cy_px: 127.5
        width_px: 320
        height_px: 256
      near_m: 1.0
      far_m: 500.0
      max_tiles: 16
    update:
      search: gauss_newton
      metric:
        metric: ssd
        blur_sigma_px: 1.0
    jitter:                 # section 4.2: small airframe motion in the truth images
      sigma_position_m: [0.01, 0.01, 0.01]
      sigma_attitude_deg: [0.02, 0.02, 0.02]
      add_to_R: true
    noise_sigma: 0
    blur_sigma_px: 0
