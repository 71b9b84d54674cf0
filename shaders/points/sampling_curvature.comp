#version 450
// Curvature-based point sampling (kernels/points/point_sampling.h, SampleByCurvature): point i is kept
// when curvature[i] >= threshold. Binding 0: curvature (float per point); 1: keep mask (bit b
// of word w = point 32 w + b). Push: SamplingPush (size.x = N, values.x = threshold).
// Dispatch: one invocation per mask word, 1-D, folded into rows of gl_NumWorkGroups.x groups.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/point_sampling.glsl"
layout(std430, binding = 0) readonly buffer Curvature { float curvature[]; };
layout(std430, binding = 1) writeonly buffer Keep { uint keep_words[]; };
layout(push_constant) uniform Push { SamplingPush p; };

void main() {
  int word = int(FoldedIndex());
  int n = p.size.x;
  if (word * 32 >= n) return;
  uint bits = 0u;
  for (int b = 0; b < 32; ++b) {
    int i = word * 32 + b;
    if (i < n && curvature[i] >= p.values.x) bits |= 1u << uint(b);
  }
  keep_words[word] = bits;
}
