#version 450
// Spatial grid build, last pass: puts each point into its cell's range of the cell-ordered
// arrays (start = the exclusive prefix sum of the counts, in the scan words). Bindings:
// 0 points (vec4), 1 point slots (uvec2 slot, rank), 2 scan words (starts), 3 order (uint point
// index per position), 4 sorted points (vec4 per position). Push: GridBuildPush.
// Dispatch: one invocation per point, 1-D folded into rows.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/spatial_grid.glsl"
layout(std430, binding = 0) readonly buffer Points { vec4 points[]; };
layout(std430, binding = 1) readonly buffer PointSlots { uvec2 point_slots[]; };
layout(std430, binding = 2) readonly buffer Scan { uint scan_words[]; };
layout(std430, binding = 3) writeonly buffer Order { uint order[]; };
layout(std430, binding = 4) writeonly buffer Sorted { vec4 sorted_points[]; };
layout(push_constant) uniform Push { GridBuildPush p; };

void main() {
  int i = int(FoldedIndex());
  if (i >= p.size.x) return;
  uvec2 slot_rank = point_slots[i];
  uint position = scan_words[slot_rank.x] + slot_rank.y;
  order[position] = uint(i);
  sorted_points[position] = points[i];
}
