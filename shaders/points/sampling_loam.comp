#version 450
// LOAM smoothness of an organized ring scan (kernels/points/point_sampling.h, SelectLoamFeatures):
// per point, |sum of (p_j - p_i) over the m ring neighbours on each side| / (2 m |p_i|), or -1
// where a neighbour lies off the ring or is missing. Binding 0: points (vec4: x y z, w = 1
// measured, 0 missing); 1: smoothness (float per point). Push: SamplingPush (size.x = N,
// size.w = ring width, params.y = m). Dispatch: one invocation per point, 1-D, folded into rows
// of gl_NumWorkGroups.x groups.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/point_sampling.glsl"
layout(std430, binding = 0) readonly buffer Points { vec4 points[]; };
layout(std430, binding = 1) writeonly buffer Smoothness { float smoothness[]; };
layout(push_constant) uniform Push { SamplingPush p; };

void main() {
  int i = int(FoldedIndex());
  int n = p.size.x;
  if (i >= n) return;
  int width = p.size.w;
  int m = p.params.y;
  int column = i % width;
  bool complete = column >= m && column + m < width && points[i].w > 0.0f;
  vec3 centre = points[i].xyz;
  vec3 sum = vec3(0.0f);
  for (int j = -m; j <= m; ++j) {
    if (j == 0) continue;
    int neighbour = complete ? i + j : i;
    complete = complete && points[neighbour].w > 0.0f;
    sum += points[neighbour].xyz - centre;
  }
  smoothness[i] = LoamSmoothness(sum, centre, m, complete);
}
