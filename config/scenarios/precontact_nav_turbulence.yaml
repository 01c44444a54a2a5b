# Thesis section 4.2 Monte Carlo scenario; see include/prenav/sim/scenario.hpp for every key.
# precontact_nav_realistic with the lead model of a tanker in light turbulence (issue 22): the
# statistics of JSBSim's MD11 on its autopilot in MIL-F-8785C turbulence of probability of
# exceedance 1e-2 at 6100 m, 160 m/s (scripts/closed_loop/, README "Closed loop"; measured
# over 120 s, two seeds: body-axis velocity random walks vy 0.10-0.21, vz 0.30-0.42 m^2/s^3,
# vx 1.1-1.2 m/s, roll 0.48-0.62 deg, pitch 0.40-0.41 deg). The closed-loop scenarios fly on it.
# Thesis 4.2.1.1 (figures 4.19-4.22) on frames the prediction did not draw (issue 12): the
# truth block below (sim/truth_frames.hpp) with every effect on at the magnitudes a
# calibrated programme would have (README, "Frames we did not draw"); the estimate starts
# off the truth by a draw from P0 (Table 4.2).
scenario:
  name: precontact_nav_turbulence
  description: "pre-contact, light turbulence lead model, H764-G, image update 1 Hz, frames the prediction did not draw"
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
    sigma_vx_m_per_s: 1.2
    psd_vy_m2_per_s3: 0.25
    psd_vz_m2_per_s3: 0.45
    tau_roll_s: 3
    sigma_roll_deg: 0.7
    tau_pitch_s: 3
    sigma_pitch_deg: 0.5
    g_m_per_s2: 9.80665
  consider:                 # what the filter knows of its calibration and model (Schmidt-Kalman)
    boresight_sigma_deg: 0.05
    focal_sigma: 0.002
    principal_point_sigma_px: 0.5
    distortion_sigma: 0.05
    model_scale_sigma: 0.003
    # What the airframe's shape leaves in the fit, calibrated on another seed (1001, 30 runs,
    # scripts/measurement_errors.py --pose-bias: the per-run means less what the calibration
    # and scale terms carry; camera axes x right, y down, z along the boresight). The
    # frame-to-frame part is left to R and the lead model: carried here too it made the NIS 3.8.
    pose_bias_sigma_m: [0.034, 0.097, 0.103]
    pose_bias_sigma_deg: [0.176, 0.083, 0.080]
    pose_bias_tau_s: 600
  initial_uncertainty:      # Table 4.2
    position_m: 5.0
    velocity_m_per_s: 0.1
    roll_pitch_deg: 1.0
    heading_deg: 5.0
initial_error:              # the estimate starts off the truth by a draw from P0 (Table 4.2)
  from_covariance: true
sensor:
  type: image
  rate_hz: 1
  synthetic:                # used when type is synthetic
    sigma_position_m: [0.05, 0.05, 0.1]
    sigma_attitude_deg: [0.1, 0.1, 0.1]
  image:
    model: ../../assets/kc135r.yaml
    renderer:
      camera:               # 320x256 LWIR imager, 50 deg horizontal field of view
        fx_px: 343.1
        fy_px: 343.1
        cx_px: 159.5
        cy_px: 127.5
        width_px: 320
        height_px: 256
        distortion_model: radtan
        distortion_coefficients: [-0.08, 0.01, 0.0, 0.0]
      near_m: 1.0
      far_m: 500.0
      max_tiles: 16
    update:
      search: direct          # update/image_update.hpp: photometric model, robust weights
      gauss_newton:           # its levels: the finest at half resolution, 4x faster than full
        downscales: [8, 4, 2] # (the white error grows, the systematic ones dominate)
        max_iterations: [8, 6, 8]
        blur_sigma_px: [2.0, 1.5, 1.0]
        prealign_min_sigma_m: 0.5   # silhouette pre-alignment and multi-start from 0.5 m up
    truth:
      airframe:
        scale_sigma: 0.003
        wing_tip_deflection_m: 0.0   # beyond the model's 1-g bend (assets/kc135r.yaml: 0.8 m)
        wing_tip_deflection_sigma_m: 0.3
        wing_flex_sigma_m: 0.1
        control_surface_sigma_deg: 1.5
        boom_elevation_sigma_deg: 2
        boom_azimuth_sigma_deg: 2
        boom_extension_sigma_m: 0.5
        shape_sigma_m: 0.05
      ir:
        temperature_sigma: 0.04
        engine_sigma: 0.06
        sun_gradient: 0.05
        gamma_sigma: 0.05
      sensor:
        supersample: 3
        blur_sigma_px: 0.7
        noise_sigma: 3
        fixed_gain_sigma: 0.01
        fixed_offset_sigma: 1.5
        gain_drift_sigma: 0.02
        offset_drift_sigma: 2
        agc: true
        dead_pixels: 6
      optics:
        focal_sigma: 0.002
        principal_point_sigma_px: 0.5
        boresight_sigma_deg: 0.05
        lever_arm_sigma_m: 0.002
        time_offset_sigma_s: 0.001
        distortion_sigma: 0.05
      background:
        sky_zenith: 20
        sky_horizon: 70
        ground: 95
        cloud_cover: 0.35
        cloud_contrast: 35
      motion:
        lead: true
        receiver_position_sigma_m: [0.5, 0.3, 0.3]
        receiver_attitude_sigma_deg: [0.5, 0.5, 0.5]
        turbulence_position_sigma_m: 0.05
        turbulence_attitude_sigma_deg: 0.1
