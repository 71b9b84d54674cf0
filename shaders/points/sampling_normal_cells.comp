#version 450
// Normal-space sampling, step 1 (kernels/points/point_sampling.h, SampleNormalSpace): how many points
// fall in each cube-map cell of the normal directions (NormalCubeCell; zero normals in none).
// Each group counts its points in shared memory, then adds its non-zero cells to the global
// counts (integer atomics: the totals do not depend on their order). Binding 0: normals (vec4,
// w unused); 1: counts (uint per cell, zeroed by the host). Push: SamplingPush (size.x = N,
// size.z = cells per face side). Dispatch: one invocation per point, 1-D, folded into rows of
// gl_NumWorkGroups.x groups.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/point_sampling.glsl"
layout(std430, binding = 0) readonly buffer Normals { vec4 normals[]; };
layout(std430, binding = 1) buffer Counts { uint counts[]; };
layout(push_constant) uniform Push { SamplingPush p; };
// 6 faces x 16 x 16 cells: the largest side point_sampling.h accepts.
const int kMaxCells = 6 * 16 * 16;
shared uint group_counts[kMaxCells];

void main() {
  int cells = 6 * p.size.z * p.size.z;
  int group_size = int(gl_WorkGroupSize.x);
  int local = int(gl_LocalInvocationIndex);
  for (int c = local; c < cells; c += group_size) group_counts[c] = 0u;
  barrier();
  int i = int(FoldedIndex());
  if (i < p.size.x) {
    int cell = NormalCubeCell(normals[i].xyz, p.size.z);
    if (cell >= 0) atomicAdd(group_counts[cell], 1u);
  }
  barrier();
  for (int c = local; c < cells; c += group_size) {
    uint count = group_counts[c];
    if (count != 0u) atomicAdd(counts[c], count);
  }
}
