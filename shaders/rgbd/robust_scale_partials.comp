#version 450
// Partial sums for a residual scale estimate (rgbd_alignment.h): each group sums a contiguous
// block of counts.y residuals (each invocation a strided slice, in a fixed order, then a fixed
// tree), so the result is the same bits run to run. pass 0 (counts.w): sum of r^2; pass 1: the
// Student-t fixed-point terms at the sigma^2 in binding 1. Only flag-2 residuals count.
// Binding 0: residual and flag (vec2); 1: scale (vec4: sigma^2, count); 2: partials (vec4 per
// group: sum, count). Push: ReducePush. Dispatch: counts.z groups of wg.x invocations.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/rgbd.glsl"
layout(std430, binding = 0) readonly buffer Residuals { vec2 residuals[]; };
layout(std430, binding = 1) readonly buffer Scale { vec4 scale[]; };
layout(std430, binding = 2) writeonly buffer Partials { vec4 partials[]; };
layout(push_constant) uniform Push { ReducePush p; };
shared vec2 sums[gl_WorkGroupSize.x];

void main() {
  int t = int(gl_LocalInvocationID.x);
  int group_size = int(gl_WorkGroupSize.x);
  int begin = int(gl_WorkGroupID.x) * p.counts.y;
  int end = min(begin + p.counts.y, p.counts.x);
  float sigma2 = p.counts.w == 1 ? scale[0].x : 1.0f;
  vec2 sum = vec2(0.0f);
  for (int i = begin + t; i < end; i += group_size) {
    vec2 rf = residuals[i];
    float used = rf.y == kRowResidual ? 1.0f : 0.0f;
    float term = p.counts.w == 1 ? StudentTScaleTerm(rf.x, sigma2, p.weighting.y) : rf.x * rf.x;
    sum += vec2(used * term, used);
  }
  sums[t] = sum;
  barrier();
  for (int stride = group_size / 2; stride > 0; stride /= 2) {
    if (t < stride) sums[t] += sums[t + stride];
    barrier();
  }
  if (t == 0) partials[gl_WorkGroupID.x] = vec4(sums[0], 0.0f, 0.0f);
}
