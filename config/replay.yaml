# prenav_replay configuration (sim::read_replay_config). A scenario file of the simulator
# (config/scenarios/*.yaml) is accepted as well: its filter and image sensor are taken.
replay:
  name: replay
  bad_input: fail           # fail: stop at the first bad record (file:line), results so far
                            # kept; skip: drop bad records and count them in the summary
  max_gap_intervals: 1.5    # an IMU step longer than this many 1/rate_hz intervals is a gap
  speed: 1.0                # --realtime: sensor seconds per wall second
  image_delay_s: 0.0        # --realtime: artificial image-processing delay (testing)
  max_delay_s: 30           # --realtime: the longest image delay re-propagated at full rate
# The estimator (filter::load_filter_config). The camera mount is replaced by the dataset's
# cam0/sensor.yaml T_BS; the IMU preset gives the filter's IMU error model.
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
# The image update; without this mapping the replay is inertial only. The renderer's camera
# intrinsics come from the dataset's cam0/sensor.yaml.
image:
  model: ../assets/kc135r.yaml
  update:
    search: gauss_newton
    metric:
      metric: ssd
      blur_sigma_px: 1.0
  extra_R_sigma_position_m: [0.0, 0.0, 0.0]     # added to R (e.g. known airframe jitter)
  extra_R_sigma_attitude_deg: [0.0, 0.0, 0.0]
