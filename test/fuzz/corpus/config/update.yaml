# Image update (issue 5): the defaults of prenav::update::UpdateConfig, every key optional.
# Read with UpdateConfig::from_config(root.child("update")); degrees at this edge only.
update:
  search: gauss_newton            # thesis | gauss_newton | sigma_point
  metric:                         # section 2.8 (gauss_newton and sigma_point)
    metric: ssd                   # ssd | gradient | gradient_threshold
    blur_sigma_px: 1.0            # Gaussian blur before every metric (2.8.1)
    gradient_threshold: 1.0       # 2.8.3, in standard deviations of the gradient magnitude
    min_stddev: 0.001             # an image flatter than this (8-bit levels) is empty
  rotation_pivot_L_m: [-20.0, 0.0, 0.0]   # the searches rotate the lead about this point
  min_frame_stddev: 2.0           # 8-bit levels; a flatter frame holds no tanker
  min_correlation: 0.3            # the best render must correlate with the frame this well
  r_floor:                        # added to R: what the model can represent
    sigma_position_m: [0.005, 0.005, 0.01]
    sigma_attitude_deg: [0.01, 0.01, 0.01]
  thesis:                         # section 3.2.2
    coarse_metric: ssd
    fine_metric: ssd              # gradient: coarse SSD then fine gradient (4.1.4)
    fine_fraction: 0.1            # the fine step, a fraction of the Cholesky step
    max_iterations: 300
    r_fit: gaussian               # gaussian (figure 3.1) | parabola
    downscale: 1
  gauss_newton:
    levels: 3                     # downscales 4, 2, 1
    max_iterations: [8, 6, 5]     # per level, coarse to fine
    blur_sigma_px: [2.0, 1.5, 1.0]
    central_differences: true     # false: 7 tiles per iteration instead of 13
    start_basin_fd_steps: 8.0     # skip coarse levels a tight (tracking) prior does not need
    tracking_reuse_jacobian: true # from full res: keep the first Jacobian, render 1 tile/iter
    fd_step_position_m: [0.05, 0.05, 0.2]     # at full resolution; a level scales them
    fd_step_attitude_deg: [0.1, 0.1, 0.1]
    lambda0: 0.001
    step_tolerance: 0.05
    coarse_step_tolerance: 0.5
    max_step_sigma: 2.0
  sigma_point:                    # section 5.2.2
    kappa: -3.0
    max_iterations: 25
    min_shrink: 0.3
    step_tolerance: 0.05
    fd_step_position_m: [0.05, 0.05, 0.2]
    fd_step_attitude_deg: [0.1, 0.1, 0.1]
    min_residual_sigma: 0.0555    # floor of the residual sigma in R (calibrated, image_update.hpp)
    downscale: 1
