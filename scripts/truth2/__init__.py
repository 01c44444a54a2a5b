"""A second truth image generator for prenav (README "A second truth generator").

It re-renders the camera frames of a recorded ASL/EuRoC dataset from the dataset's truth
poses with its own image-formation model: Embree ray tracing (through trimesh and embreex)
of the tanker mesh, its own pinhole + radial-tangential lens, supersampling, a physical LWIR
emission model (band-integrated Planck radiance of per-part temperatures from the flight
condition), a sky with clouds of its own, optics blur, detector noise and fixed pattern, and
an automatic gain control into 8 bits. It shares no rendering or camera code with the
prediction: it imports nothing of prenav and uses neither OpenGL/EGL nor prenav's shaders or
camera model. Modules, one concept each:

  frames    rotations, quaternions, ECEF <-> geodetic, the NED frame
  lens      the pinhole + radtan camera and the true camera of a run
  airframe  the tanker mesh in the lead body frame and how the real one differs
  emission  Planck radiance, the airframe's temperatures, the sky and clouds
  detector  optics blur, pixel-area integration, noise, fixed pattern, AGC
  dataset   reading the recorded dataset and writing the re-rendered one
  render    one frame: rays, Embree hits, radiance, detector
"""
