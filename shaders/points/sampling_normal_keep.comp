#version 450
// Normal-space sampling, step 2 (kernels/points/point_sampling.h, SampleNormalSpace): point i in cell
// c (NormalCubeCell) is kept when the cell is enabled and PointHash(seed, i) <= the cell's
// limit (the host derives both from the counts of step 1). Binding 0: normals (vec4, w unused);
// 1: cell rule (2 uint per cell: enabled, limit); 2: keep mask (bit b of word w = point
// 32 w + b). Push: SamplingPush (size.x = N, size.y = seed bits, size.z = cells per face side).
// Dispatch: one invocation per mask word, 1-D, folded into rows of gl_NumWorkGroups.x groups.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/point_sampling.glsl"
layout(std430, binding = 0) readonly buffer Normals { vec4 normals[]; };
layout(std430, binding = 1) readonly buffer CellRule { uint cell_rule[]; };
layout(std430, binding = 2) writeonly buffer Keep { uint keep_words[]; };
layout(push_constant) uniform Push { SamplingPush p; };

void main() {
  int word = int(FoldedIndex());
  int n = p.size.x;
  if (word * 32 >= n) return;
  uint bits = 0u;
  for (int b = 0; b < 32; ++b) {
    int i = word * 32 + b;
    if (i >= n) break;
    int cell = NormalCubeCell(normals[i].xyz, p.size.z);
    if (cell < 0) continue;
    bool keep = cell_rule[2 * cell] != 0u &&
                PointHash(uint(p.size.y), uint(i)) <= cell_rule[2 * cell + 1];
    if (keep) bits |= 1u << uint(b);
  }
  keep_words[word] = bits;
}
