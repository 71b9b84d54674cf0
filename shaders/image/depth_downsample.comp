#version 450
// One pyramid step: depth-aware 2x2 reduction of sanitized metres (pyramid.h).
// Binding 0: level l (float, in_size); binding 1: level l + 1 (float, out_size).
// Push: DownsamplePush. Dispatch: ceil(out_w / wg.x) x ceil(out_h / wg.y).
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/depth_layout.h"
#include "common/depth.glsl"
layout(std430, binding = 0) readonly buffer Fine { float fine[]; };
layout(std430, binding = 1) writeonly buffer Coarse { float coarse[]; };
layout(push_constant) uniform Push { DownsamplePush p; };

float FineAt(int u, int v) {
  return (u < p.in_size.x && v < p.in_size.y) ? fine[v * p.in_size.x + u] : 0.0f;
}

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= p.out_size.x || px.y >= p.out_size.y) return;
  int u = 2 * px.x;
  int v = 2 * px.y;
  coarse[px.y * p.out_size.x + px.x] = DownsampleDepthBlock(
      FineAt(u, v), FineAt(u + 1, v), FineAt(u, v + 1), FineAt(u + 1, v + 1), p.max_depth_jump_ratio);
}
