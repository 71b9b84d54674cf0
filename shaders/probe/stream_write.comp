#version 450
// Streaming floor of a normals-shaped kernel: each invocation reads the 32-bit word holding its
// pixel's uint16 depth and writes two vec4 built from it (the point and normal slots), no math.
// Binding 0: depth words (uint16 pairs); 1, 2: vec4 outputs of width * height elements.
// Push: ivec4(width, height, 0, 0). Dispatch: ceil(width / wg.x) x ceil(height / wg.y).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(std430, binding = 0) readonly buffer Depth { uint depth_words[]; };
layout(std430, binding = 1) writeonly buffer First { vec4 first[]; };
layout(std430, binding = 2) writeonly buffer Second { vec4 second[]; };
layout(push_constant) uniform Push { ivec4 size; } p;

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= p.size.x || px.y >= p.size.y) return;
  int i = px.y * p.size.x + px.x;
  float word = uintBitsToFloat(depth_words[i >> 1]);
  first[i] = vec4(word);
  second[i] = vec4(word);
}
