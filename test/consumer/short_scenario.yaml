# A 6 s pre-contact run (precontact_nav, shortened) recorded as the consumers' dataset.
scenario:
  name: consumer_short
  description: "pre-contact, 6 s, image update 1 Hz: the consumer test's dataset"
  duration_s: 6
  runs: 1
  seed: 3
trajectory:
  type: straight_level
  lat_deg: 39.78
  lon_deg: -84.05
  alt_m: 7620
  heading_deg: 0
  speed_m_per_s: 200
  duration_s: 8
formation:
  mode: precontact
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
  initial_uncertainty:
    position_m: 5.0
    velocity_m_per_s: 0.1
    roll_pitch_deg: 1.0
    heading_deg: 5.0
sensor:
  type: image
  rate_hz: 1
  image:
    model: ../../assets/kc135r.yaml
    renderer:
      camera:
        fx_px: 343.1
        fy_px: 343.1
        cx_px: 159.5
        cy_px: 127.5
        width_px: 320
        height_px: 256
      max_tiles: 16
    update:
      search: gauss_newton
    jitter:
      sigma_position_m: [0.01, 0.01, 0.01]
      sigma_attitude_deg: [0.02, 0.02, 0.02]
      add_to_R: true
