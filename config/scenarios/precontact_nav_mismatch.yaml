# Thesis section 4.2 Monte Carlo scenario; see include/prenav/sim/scenario.hpp for every key.
# New: model mismatch (as in the flight test): the truth images show a different KC-135 model
# (../shared/models/flightgear-kc135/KC135.ac through config/models/kc135_flightgear.yaml).
scenario:
  name: precontact_nav_mismatch
  description: "pre-contact, H764-G, truth images of the FlightGear KC-135 model, predictions of kc135r"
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
sensor:
  type: image
  rate_hz: 1
  synthetic:                # used when type is synthetic
    sigma_position_m: [0.05, 0.05, 0.1]
    sigma_attitude_deg: [0.1, 0.1, 0.1]
  image:
    model: ../../assets/kc135r.yaml
    truth_model: ../models/kc135_flightgear.yaml   # the "real" tanker differs from the prediction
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
      model_scale_sigma: 0.1          # the FlightGear airframe is ~10% larger than kc135r
      model_attitude_sigma_deg: 1.5   # its tail and nacelles tilt the best fit (measured ~1 deg)
      occlusion:            # off: the check cannot tell an unmodelled airframe from an
        enabled: false      # occluder (with it on, 495 of 590 frames were refused as occluded)
      metric:
        metric: ssd
        blur_sigma_px: 1.0
    jitter:                 # section 4.2: small airframe motion in the truth images
      sigma_position_m: [0.01, 0.01, 0.01]
      sigma_attitude_deg: [0.02, 0.02, 0.02]
      add_to_R: true
    noise_sigma: 0
    blur_sigma_px: 0
