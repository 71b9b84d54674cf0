#version 450
// Voxel downsampling, step 1 (kernels/points/voxel_downsample.h): flag[i] = 1 where point i owns its
// voxel (is its lowest index), for the exclusive scan that numbers voxels by first occurrence.
// Bindings: 0 slots (ivec4), 1 point slots (uvec2 slot, rank), 2 flags (uint, the voxel scan's
// words 0..n-1). Push: VoxelPush. Dispatch: one invocation per point, 1-D folded into rows.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/spatial_grid.glsl"
layout(std430, binding = 0) readonly buffer Slots { ivec4 slots[]; };
layout(std430, binding = 1) readonly buffer PointSlots { uvec2 point_slots[]; };
layout(std430, binding = 2) writeonly buffer Flags { uint flags[]; };
layout(push_constant) uniform Push { VoxelPush p; };

void main() {
  int i = int(FoldedIndex());
  if (i > p.size.x) return;
  flags[i] = i < p.size.x && slots[point_slots[i].x].w == i ? 1u : 0u;
}
