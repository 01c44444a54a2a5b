// Batch IR renderer, geometry stage: used only where the vertex shader cannot write gl_Layer.
// Passes each triangle through unchanged, into the layer (tile) of its instance.
layout(triangles) in;
layout(triangle_strip, max_vertices = 3) out;

in float g_intensity[];
flat in int g_layer[];
out float f_intensity;
#ifdef PRENAV_GEOMETRY_OUTPUTS
in vec3 g_position_L[];
flat in int g_group[];
out vec3 f_position_L;
flat out int f_group;
#endif

void main() {
  for (int i = 0; i < 3; ++i) {
    gl_Position = gl_in[i].gl_Position;
    f_intensity = g_intensity[i];
#ifdef PRENAV_GEOMETRY_OUTPUTS
    f_position_L = g_position_L[i];
    f_group = g_group[i];
#endif
    gl_Layer = g_layer[0];
    EmitVertex();
  }
  EndPrimitive();
}
