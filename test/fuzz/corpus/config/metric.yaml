metric:
  metric: gradient_threshold
  blur_sigma_px: 1.0
  gradient_threshold: 1.0
