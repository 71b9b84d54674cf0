#version 450
// Spatial grid build, pass 1 (kernels/search/spatial_grid.h): empties the hash table and zeroes the
// per-slot point counts. Bindings: 0 slots (ivec4 cell xyz, owner; S entries), 1 scan words
// (counts in words 0..S), 2 stats (uint: occupied cells). Push: GridBuildPush.
// Dispatch: one invocation per slot (S + 1), 1-D folded into rows of gl_NumWorkGroups.x groups.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/spatial_grid.glsl"
layout(std430, binding = 0) writeonly buffer Slots { ivec4 slots[]; };
layout(std430, binding = 1) writeonly buffer Scan { uint scan_words[]; };
layout(std430, binding = 2) writeonly buffer Stats { uint stats[]; };
layout(push_constant) uniform Push { GridBuildPush p; };

void main() {
  int i = int(FoldedIndex());
  int slot_count = p.size.y;
  if (i > slot_count) return;
  if (i < slot_count) slots[i] = ivec4(0, 0, 0, kGridNoOwner);
  scan_words[i] = 0u;
  if (i == 0) stats[0] = 0u;
}
