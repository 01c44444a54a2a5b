// Batch IR renderer, vertex stage. The C++ side prepends #version, PRENAV_MAX_TILES and, when
// the vertex shader may write gl_Layer (ARB_shader_viewport_layer_array), PRENAV_VS_LAYER;
// PRENAV_GEOMETRY_OUTPUTS adds the lead-frame position and the temperature group.
// Instance k of a draw starting at tile u_first_tile draws pose and layer u_first_tile + k;
// every layer uses the same projection, so a tile is bit for bit the single render of its pose.
//
// Long-wave IR emission, per vertex (model in batch_renderer.hpp):
//   I = T (1 - k_grazing (1 - |cos theta|)^2),  theta between the normal and the line of sight.
// Shading per vertex keeps one interpolated value per triangle, which is what makes the
// software rasteriser fast; the emission varies slowly across the airframe anyway.
#ifdef PRENAV_VS_LAYER
#define g_intensity f_intensity
#define g_position_L f_position_L
#define g_group f_group
#endif

layout(std140) uniform Poses {
  mat4 u_model_view[PRENAV_MAX_TILES];  // [C_L_c s_c; 0 1]: lead frame -> camera frame
};
// Pinhole projection to clip space (see batch_renderer.cpp): x_clip = a_x x + b_x z,
// y_clip = a_y y + b_y z, z_clip = a_z z + b_z, w_clip = z.
uniform vec4 u_proj_xy;  // (a_x, b_x, a_y, b_y)
uniform vec2 u_proj_z;   // (a_z, b_z)
uniform float u_grazing;  // k_grazing
uniform int u_first_tile;  // tile of instance 0 of this draw (draws may cover a range of tiles)

layout(location = 0) in vec3 a_position_L;
layout(location = 1) in vec3 a_normal_L;
layout(location = 2) in float a_temperature;
layout(location = 3) in float a_group;

out float g_intensity;
#ifdef PRENAV_GEOMETRY_OUTPUTS
out vec3 g_position_L;
flat out int g_group;
#endif
#ifndef PRENAV_VS_LAYER
flat out int g_layer;
#endif

void main() {
  int tile = u_first_tile + gl_InstanceID;
  mat4 mv = u_model_view[tile];
  vec3 p = (mv * vec4(a_position_L, 1.0)).xyz;
  vec3 n = mat3(mv) * a_normal_L;
  float nn = dot(n, n);
  float pp = dot(p, p);
  float cos_theta = 1.0;  // a vertex without a normal (or at the eye): seen face on
  if (nn > 1e-12 && pp > 1e-12) cos_theta = min(abs(dot(n, p)) * inversesqrt(nn * pp), 1.0);
  float g = 1.0 - cos_theta;
  g_intensity = clamp(a_temperature * (1.0 - u_grazing * g * g), 0.0, 1.0);
#ifdef PRENAV_GEOMETRY_OUTPUTS
  g_position_L = a_position_L;
  g_group = int(a_group + 0.5);
#endif
  gl_Position = vec4(u_proj_xy.x * p.x + u_proj_xy.y * p.z, u_proj_xy.z * p.y + u_proj_xy.w * p.z,
                     u_proj_z.x * p.z + u_proj_z.y, p.z);
#ifdef PRENAV_VS_LAYER
  gl_Layer = tile;
#else
  g_layer = tile;
#endif
}
