#version 450
// Partial normal equations (rgbd_alignment.h): each group reduces a contiguous block of
// counts.y residual rows, weighted by RobustWeight (cost RobustCost) at sigma^2 (counts.w = 1: from binding 2,
// else weighting.w), to one NormalSums (8 vec4), in a fixed order and a fixed tree.
// Binding 0, 1: rows (ResidualRow's two vec4); 2: scale (vec4: sigma^2, count); 3: partials
// (8 vec4 per group). Push: ReducePush. Dispatch: counts.z groups of wg.x invocations.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/rgbd.glsl"
layout(std430, binding = 0) readonly buffer RowsA { vec4 rows_a[]; };
layout(std430, binding = 1) readonly buffer RowsB { vec4 rows_b[]; };
layout(std430, binding = 2) readonly buffer Scale { vec4 scale[]; };
layout(std430, binding = 3) writeonly buffer Partials { NormalSums partials[]; };
layout(push_constant) uniform Push { ReducePush p; };
shared NormalSums sums[gl_WorkGroupSize.x];

void main() {
  int t = int(gl_LocalInvocationID.x);
  int group_size = int(gl_WorkGroupSize.x);
  int begin = int(gl_WorkGroupID.x) * p.counts.y;
  int end = min(begin + p.counts.y, p.counts.x);
  float sigma2 = p.counts.w == 1 ? scale[0].x : p.weighting.w;
  NormalSums sum = ZeroSums();
  for (int i = begin + t; i < end; i += group_size) {
    ResidualRow row;
    row.translation_r = rows_a[i];
    row.rotation_flag = rows_b[i];
    float r = row.translation_r.w;
    sum = AddResidual(sum, row, RobustWeight(r, sigma2, p), RobustCost(r, sigma2, p));
  }
  sums[t] = sum;
  barrier();
  for (int stride = group_size / 2; stride > 0; stride /= 2) {
    if (t < stride) sums[t] = AddSums(sums[t], sums[t + stride]);
    barrier();
  }
  if (t == 0) partials[gl_WorkGroupID.x] = sums[0];
}
