# Default receiver camera and renderer settings (render::RendererConfig::from_config).
# A 640x512 long-wave IR imager with a 50 deg horizontal field of view: fx = 320 / tan(25 deg).
# The camera mount (wing body -> camera, pitched up 28 deg) belongs to the EKF config.
camera:
  fx_px: 686.2
  fy_px: 686.2
  cx_px: 319.5
  cy_px: 255.5
  width_px: 640
  height_px: 512
downscale: 1          # tiles at camera/downscale resolution
platform: auto        # auto | surfaceless (Mesa, llvmpipe) | device (EGL device, GPUs)
near_m: 1.0           # clip planes: good for 3-300 m
far_m: 500.0
max_tiles: 64         # poses per render call
grazing_darkening: 0.35
