// Batch IR renderer, fragment stage: the interpolated per-vertex IR emission (ir.vert); with
// PRENAV_GEOMETRY_OUTPUTS also the lead-frame point and the emission in its group's channel.
in float f_intensity;
#ifdef PRENAV_GEOMETRY_OUTPUTS
in vec3 f_position_L;
flat in int f_group;
layout(location = 1) out vec4 o_surface;
layout(location = 2) out vec4 o_groups;
#endif

layout(location = 0) out vec4 o_intensity;

void main() {
  o_intensity = vec4(f_intensity);
#ifdef PRENAV_GEOMETRY_OUTPUTS
  o_surface = vec4(f_position_L, 1.0);
  vec4 g = vec4(0.0);
  g[clamp(f_group, 0, 3)] = f_intensity;
  o_groups = g;
#endif
}
