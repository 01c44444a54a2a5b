# Relative-navigation EKF defaults (prenav::filter::FilterConfig). Units are in the key names;
# degrees are converted to radians when the file is read. Every key is required unless
# marked optional.
filter:
  # Covariance propagation (Van Loan) rate; the INS mechanizes at the IMU rate.
  filter_rate_hz: 10
  # Relinearisations of each relative-pose update (iterated EKF); 1 is the plain EKF.
  # Optional (default 5).
  update_iterations: 5
  # The second-order term of the lead's velocity rotation by its attitude error in the
  # covariance (filter/model.hpp); false keeps (3.20)'s first order only. Optional (true).
  second_order_lead_velocity: true
  # Wing IMU error model (3.1)-(3.4): a preset name (config/imu/<name>.yaml) or a path.
  imu_preset: hg1700
  # Camera (2.42)-(2.43): centre in the wing body frame, and the roll/pitch/yaw of its
  # optical axis frame relative to the body; +28 deg pitch as in the flight test (2.9.2).
  camera:
    lever_arm_W_m: [5.0, 0.0, 0.3]
    boresight_rpy_deg: [0.0, 28.0, 0.0]
  # Lead (tanker) kinematic model (3.9)-(3.14), tuned for a tanker on autopilot in smooth air.
  lead_model:
    vx_ref_m_per_s: 0       # v_x = vx_ref + Gauss-Markov deviation; 0: the initial estimate
    tau_vx_s: 60            # (3.9) correlation time of the v_x deviation
    sigma_vx_m_per_s: 0.5   # (3.9) steady-state sigma; driving PSD 2 sigma^2 / tau
    psd_vy_m2_per_s3: 2.5e-3  # (3.10) white-noise PSD of v_y'
    psd_vz_m2_per_s3: 2.5e-3  # (3.11) white-noise PSD of v_z'
    tau_roll_s: 10          # (3.12)
    sigma_roll_deg: 0.5
    tau_pitch_s: 10         # (3.13)
    sigma_pitch_deg: 0.3
    g_m_per_s2: 9.80665     # g of the heading rate g tan(phi) / v_x (3.14)
  # Table 4.2, 1 sigma, the same for both aircraft; the biases start at the IMU model's sigmas.
  initial_uncertainty:
    position_m: 5.0
    velocity_m_per_s: 0.1
    roll_pitch_deg: 1.0
    heading_deg: 5.0
  # Measurement integrity (filter/health.hpp, filter/config.hpp). Optional mapping; when
  # present every key is required but repeated_frame_window_s and agree_frames.
  integrity:
    gate_nis: 22.46           # NIS gate; chi2(6) 99.9 % point
    reacquire_after: 5        # K consecutive rejected updates -> re-acquire
    reacquire_inflation: 4.0  # variance factor on the image update's prior (sigmas x2)
    max_inflation: 100.0      # cap of the factor as rejections continue (sigmas x10)
    agree_frames: 3           # this many gated frames that agree re-initialise (0: off)
