# Image update (issue 5): the defaults of prenav::update::UpdateConfig, every key optional.
# Read with UpdateConfig::from_config(root.child("update")); degrees at this edge only.
update:
  search: gauss_newton            # thesis | gauss_newton | sigma_point
  metric:                         # section 2.8 (gauss_newton and sigma_point)
    metric: ssd                   # ssd | gradient | gradient_threshold
    blur_sigma_px: 1.0            # Gaussian blur before every metric (2.8.1)
    gradient_threshold: 1.0       # 2.8.3, in standard deviations of the gradient magnitude
    min_stddev: 0.001             # an image flatter than this (8-bit levels) is empty
  # rotation_pivot_L_m: [-20.0, 0.0, 0.0]  # the searches rotate the lead about this point;
  #                      unset, the model's (its sidecar's, else the middle of its bounds)
  min_frame_stddev: 2.0           # 8-bit levels; a flatter frame holds no tanker
  min_correlation: 0.3            # the best render must correlate with the frame this well
  model_scale_sigma: 0.0          # model uncertainty in R: scale (fraction), see image_update.hpp
  model_attitude_sigma_deg: 0.0   # ... and the tilt that shape differences cause
  occlusion:                      # refuse a result that leaves part of the frame unexplained
    enabled: true                 #   (vision/occlusion.hpp: glare, the boom across the view)
    residual_level: 30            # 8-bit levels off the photometric fit: unexplained pixel
    min_width_px: 5               # narrower regions are edge errors (morphological opening)
    max_fraction: 0.05            # unexplained area / rendered silhouette area
  r_floor:                        # added to R: what the model can represent (calibrated)
    sigma_position_m: [0.001, 0.001, 0.002]
    sigma_attitude_deg: [0.002, 0.002, 0.002]
  thesis:                         # section 3.2.2
    coarse_metric: ssd
    fine_metric: ssd              # gradient: coarse SSD then fine gradient (4.1.4)
    fine_fraction: 0.1            # the fine step, a fraction of the Cholesky step
    max_iterations: 300
    r_fit: gaussian               # gaussian (figure 3.1) | parabola
    downscale: 1
  gauss_newton:
    levels: 3                     # downscales 4, 2, 1
    max_iterations: [8, 6, 8]     # per level, coarse to fine
    blur_sigma_px: [2.0, 1.5, 1.0]
    central_differences: true     # false: 7 tiles per iteration instead of 13
    start_basin_fd_steps: 8.0     # skip coarse levels a tight (tracking) prior does not need
    tracking_reuse_jacobian: true # prior needs no coarsest level: keep J at full res (chord)
    fd_step_position_m: [0.05, 0.05, 0.2]     # at full resolution; a level scales them
    fd_step_attitude_deg: [0.1, 0.1, 0.1]
    lambda0: 0.001
    step_tolerance: 0.05
    coarse_step_tolerance: 0.5
    max_step_sigma: 2.0
    min_residual_sigma: 0.06      # floor of the residual sigma in R (calibrated, image_update.cpp)
    prealign_iterations: 6        # silhouette-moment pre-alignment for a wide (acquisition) prior
    prealign_retry_correlation: 0.9  # ... and restart from its sigma points below this correlation
    prealign_min_sigma_m: 4.0     # ... when the prior's largest position sigma exceeds this
  sigma_point:                    # section 5.2.2: sigma points, full normal equations
    kappa: -3.0
    max_iterations: 25
    min_shrink: 0.3
    step_tolerance: 0.05
    fd_step_position_m: [0.05, 0.05, 0.2]
    fd_step_attitude_deg: [0.1, 0.1, 0.1]
    min_residual_sigma: 0.0555    # floor of the residual sigma in R (calibrated, image_update.hpp)
    downscale: 1
