// Batch IR renderer, fragment stage: the interpolated per-vertex IR emission (ir.vert).
in float f_intensity;

layout(location = 0) out vec4 o_intensity;

void main() { o_intensity = vec4(f_intensity); }
