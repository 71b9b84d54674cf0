#version 450
// One intensity pyramid step: the mean of each 2x2 block (of what exists at an odd last row or
// column), rgbd_frame.h. Binding 0: level l (size.xy); 1: level l + 1 (size.zw).
// Push: ImageSizePush. Dispatch: ceil(out_w / wg.x) x ceil(out_h / wg.y).
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/rgbd.glsl"
layout(std430, binding = 0) readonly buffer Fine { float fine[]; };
layout(std430, binding = 1) writeonly buffer Coarse { float coarse[]; };
layout(push_constant) uniform Push { ImageSizePush p; };

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= p.size.z || px.y >= p.size.w) return;
  int u = 2 * px.x;
  int v = 2 * px.y;
  bool right = u + 1 < p.size.x;
  bool below = v + 1 < p.size.y;
  float a = fine[v * p.size.x + u];
  float b = right ? fine[v * p.size.x + u + 1] : 0.0f;
  float c = below ? fine[(v + 1) * p.size.x + u] : 0.0f;
  float d = right && below ? fine[(v + 1) * p.size.x + u + 1] : 0.0f;
  float count = (right ? 2.0f : 1.0f) * (below ? 2.0f : 1.0f);
  coarse[px.y * p.size.z + px.x] = BlockMean(a, b, c, d, count);
}
