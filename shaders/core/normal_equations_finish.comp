#version 450
// Sums the counts.z partials of normal_equations_partials or icp_reduce in a fixed order and
// tree into the packed normal equations (one NormalSums). Binding 0: partials; 1: result.
// Push: ReduceCountsPush. Dispatch: one group of wg.x invocations.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/normal_equations.glsl"
layout(std430, binding = 0) readonly buffer Partials { NormalSums partials[]; };
layout(std430, binding = 1) writeonly buffer Result { NormalSums result[]; };
layout(push_constant) uniform Push { ReduceCountsPush p; };
shared NormalSums sums[gl_WorkGroupSize.x];

void main() {
  int t = int(gl_LocalInvocationID.x);
  int group_size = int(gl_WorkGroupSize.x);
  NormalSums sum = ZeroSums();
  for (int i = t; i < p.counts.z; i += group_size) sum = AddSums(sum, partials[i]);
  sums[t] = sum;
  barrier();
  for (int stride = group_size / 2; stride > 0; stride /= 2) {
    if (t < stride) sums[t] = AddSums(sums[t], sums[t + stride]);
    barrier();
  }
  if (t == 0) result[0] = sums[0];
}
