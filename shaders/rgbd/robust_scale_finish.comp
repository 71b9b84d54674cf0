#version 450
// Sums robust_scale_partials' counts.z partials in a fixed order and writes the scale
// sigma^2 = max(sum / count, smallest sigma^2); with no residual, the fallback sigma^2
// (weighting.w). Binding 0: partials; 1: scale (vec4: sigma^2, count). Push: ReducePush.
// Dispatch: one group of wg.x invocations.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/rgbd.glsl"
layout(std430, binding = 0) readonly buffer Partials { vec4 partials[]; };
layout(std430, binding = 1) writeonly buffer Scale { vec4 scale[]; };
layout(push_constant) uniform Push { ReducePush p; };
shared vec2 sums[gl_WorkGroupSize.x];

void main() {
  int t = int(gl_LocalInvocationID.x);
  int group_size = int(gl_WorkGroupSize.x);
  vec2 sum = vec2(0.0f);
  for (int i = t; i < p.counts.z; i += group_size) sum += vec2(partials[i]);
  sums[t] = sum;
  barrier();
  for (int stride = group_size / 2; stride > 0; stride /= 2) {
    if (t < stride) sums[t] += sums[t + stride];
    barrier();
  }
  if (t == 0) {
    float count = sums[0].y;
    float sigma2 = count > 0.0f ? max(sums[0].x / count, p.scale.x) : p.weighting.w;
    scale[0] = vec4(sigma2, count, 0.0f, 0.0f);
  }
}
