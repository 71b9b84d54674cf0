#version 450
// k nearest target points within a radius (kernels/correspondences.h, FindKNearest): per
// query, the k smallest (distance2, index) pairs among the grid cells the radius box touches,
// kept sorted by insertion. Bindings: 0 slots (ivec4), 1 scan words (starts), 2 order (uint),
// 3 sorted target points (vec4), 4 queries (vec4), 5 out indices (int, k per query, -1
// padded), 6 out distance2 (float, k per query, 0 padded). Push: SearchPush (rows unused,
// size.z = k <= 64). Dispatch: one invocation per query, 1-D folded into rows.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/spatial_grid.glsl"
layout(std430, binding = 0) readonly buffer Slots { ivec4 slots[]; };
layout(std430, binding = 1) readonly buffer Scan { uint starts[]; };
layout(std430, binding = 2) readonly buffer Order { uint order[]; };
layout(std430, binding = 3) readonly buffer Sorted { vec4 sorted_points[]; };
layout(std430, binding = 4) readonly buffer Queries { vec4 queries[]; };
layout(std430, binding = 5) writeonly buffer OutIndex { int out_index[]; };
layout(std430, binding = 6) writeonly buffer OutDistance2 { float out_distance2[]; };
layout(push_constant) uniform Push { SearchPush p; };

const int kMaxK = 64;

void main() {
  int i = int(gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x +
              gl_GlobalInvocationID.x);
  if (i >= p.size.x) return;
  int k_wanted = p.size.z;
  float inv_cell = p.cell.x;
  float radius = p.cell.z;
  float radius2 = p.cell.w;
  vec3 q = queries[i].xyz;
  int found_index[kMaxK];
  float found_d2[kMaxK];
  int found = 0;
  if (!any(isnan(q)) && !any(isinf(q)) && QueryInRange(q, inv_cell)) {
    uint mask = uint(p.size.y) - 1u;
    ivec3 lo = CellOf(vec3(q.x - radius, q.y - radius, q.z - radius), inv_cell);
    ivec3 hi = CellOf(vec3(q.x + radius, q.y + radius, q.z + radius), inv_cell);
    for (int cz = lo.z; cz <= hi.z; ++cz) {
      for (int cy = lo.y; cy <= hi.y; ++cy) {
        for (int cx = lo.x; cx <= hi.x; ++cx) {
          ivec3 cell = ivec3(cx, cy, cz);
          float bound = found == k_wanted ? found_d2[found - 1] : radius2;
          if (CellLowerBound2(cell, q, p.cell.y) > bound) continue;
          uint slot = CellHash(cell) & mask;
          ivec4 s = slots[slot];
          while (s.w != kGridNoOwner && !SameCell(s.xyz, cell)) {
            slot = (slot + 1u) & mask;
            s = slots[slot];
          }
          if (s.w == kGridNoOwner) continue;
          uint end = starts[slot + 1u];
          for (uint k = starts[slot]; k < end; ++k) {
            float d2 = Distance2(sorted_points[k].xyz, q);
            if (d2 > radius2) continue;
            int j = int(order[k]);
            if (found == k_wanted &&
                !Precedes(d2, j, found_d2[found - 1], found_index[found - 1])) {
              continue;
            }
            int at = found < k_wanted ? found : k_wanted - 1;
            if (found < k_wanted) ++found;
            while (at > 0 && Precedes(d2, j, found_d2[at - 1], found_index[at - 1])) {
              found_d2[at] = found_d2[at - 1];
              found_index[at] = found_index[at - 1];
              --at;
            }
            found_d2[at] = d2;
            found_index[at] = j;
          }
        }
      }
    }
  }
  int base = i * k_wanted;
  for (int m = 0; m < k_wanted; ++m) {
    out_index[base + m] = m < found ? found_index[m] : -1;
    out_distance2[base + m] = m < found ? found_d2[m] : 0.0f;
  }
}
