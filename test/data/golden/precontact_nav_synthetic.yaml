# The pinned run of the parity test (test/sim/parity_test.cpp): pre-contact, straight and
# level, H764-G, the estimate starting off the truth by a draw from P0, and at 1 Hz the
# synthetic pose sensor (truth [+] N(0, R)) in place of the image update - no renderer and no
# image search, whose rasterisation and discrete steps differ between machines, so that every
# number of the run depends on nothing but IEEE arithmetic and libm's last bits.
# Re-recorded 2026-12-20: the second-order lead-velocity term of the covariance (issue 20,
# filter/model.hpp) moves the acquisition's sigmas and what the gate and later updates do.
scenario:
  name: precontact_nav_synthetic
  description: "pre-contact, straight and level, H764-G, synthetic pose sensor 1 Hz"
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
initial_error:
  from_covariance: true
sensor:
  type: synthetic
  rate_hz: 1
  synthetic:                # used when type is synthetic
    sigma_position_m: [0.05, 0.05, 0.1]
    sigma_attitude_deg: [0.1, 0.1, 0.1]
