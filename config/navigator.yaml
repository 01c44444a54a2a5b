# A navigator as flight software builds it (nav::read_navigator_config, prenav_create, Python
# prenav.Navigator): the filter and the image update of the main job (precontact_nav_realistic),
# the camera the filter believes, and how the online pipeline treats time and frames. Units are
# in the key names; degrees are converted to radians when the file is read. Paths are relative
# to this file; imu_preset names are looked up in $PRENAV_CONFIG_DIR and the installed config/
# (io/data_paths.hpp). Every key of `navigator:` and `image:` but `model` is optional.
navigator:
  mode: thread              # thread: the image update on a worker thread (flight software);
                            # synchronous: measured inside feed_frame (replays, tests)
  frame_policy: queue_one   # a frame arriving while one is measured: queue_one | drop_oldest |
                            # drop_newest (nav/navigator.hpp)
  history_s: 10             # how far back a delayed frame may be applied (re-propagation)
  max_frame_rate_hz: 100    # sizes the history's buffers
  max_gap_intervals: 1.5    # an IMU gap beyond this many nominal intervals is bridged, counted
  vision_timeout_s: 3       # vision reported degraded after this long without an accepted frame
  # Protection levels (filter/protection.hpp): error bounds at this risk per epoch, from the
  # covariance (with the consider terms) and a fault in any of the last fault_hypotheses
  # image measurements, each faulted with prior probability fault_probability.
  integrity_risk: 1.0e-7
  fault_probability: 1.0e-3
  fault_hypotheses: 3
  alert_limit_precontact_m: 3.0   # radial; the integrity alert when the PL exceeds it
  alert_limit_contact_m: 1.5      # the boom's 5 ft envelope
filter:                     # config/filter.yaml explains every key
  filter_rate_hz: 10
  imu_preset: h764g         # config/imu/h764g.yaml: navigation grade
  camera:                   # the mount the filter believes (2.42)-(2.43)
    lever_arm_W_m: [5.0, 0.0, 0.3]
    boresight_rpy_deg: [0.0, 28.0, 0.0]
  lead_model:               # the tanker's kinematics (3.9)-(3.14)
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
  consider:                 # what the filter knows of its calibration and model (Schmidt-Kalman)
    boresight_sigma_deg: 0.05
    focal_sigma: 0.002
    principal_point_sigma_px: 0.5
    distortion_sigma: 0.05
    model_scale_sigma: 0.003
    pose_bias_sigma_m: [0.034, 0.097, 0.103]
    pose_bias_sigma_deg: [0.176, 0.083, 0.080]
    pose_bias_tau_s: 600
  initial_uncertainty:      # Table 4.2, 1 sigma (used when the initial state carries no P0)
    position_m: 5.0
    velocity_m_per_s: 0.1
    roll_pitch_deg: 1.0
    heading_deg: 5.0
image:
  model: ../assets/kc135r.yaml   # the tanker's model sidecar (render/model.hpp)
  renderer:
    camera:                 # the calibration the filter believes: 320x256 LWIR, 50 deg HFOV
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
  update:                   # config/update.yaml explains every key
    search: direct          # photometric model, robust weights (update/image_update.hpp)
    gauss_newton:           # acquisition's levels
      downscales: [8, 4, 2]
      max_iterations: [8, 6, 8]
      blur_sigma_px: [2.0, 1.5, 1.0]
      prealign_min_sigma_m: 0.5
