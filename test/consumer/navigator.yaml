# The navigator flight software would build (nav::read_navigator_config): the filter and the
# image update of short_scenario.yaml, measuring synchronously so that the C and the C++
# consumer see the very same results.
navigator:
  mode: synchronous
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
  extra_R_sigma_position_m: [0.01, 0.01, 0.01]
  extra_R_sigma_attitude_deg: [0.02, 0.02, 0.02]
