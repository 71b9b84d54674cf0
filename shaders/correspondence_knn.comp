#version 450
// k nearest target points within a radius (kernels/correspondences.h, FindKNearest): per
// query, the k smallest (distance2, index) pairs among the grid cells the radius box touches,
// kept sorted by insertion: the query's own cell first, then the rest of the box, skipping a
// cell when its extent or the box of its points (grid_cell_boxes.comp) is beyond the k-th
// distance so far. Bindings: 0 slots (ivec4), 1 scan words (starts), 2 order (uint), 3 sorted
// target points (vec4), 4 queries (vec4), 5 out indices (int, k per query, -1 padded), 6 out
// distance2 (float, k per query, 0 padded), 7 cell boxes (vec4 x 2 at each cell's first
// position). Push: SearchPush (rows unused, size.z = k <= 64). Dispatch: one invocation per
// query, 1-D folded into rows.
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
layout(std430, binding = 7) readonly buffer Boxes { vec4 boxes[]; };
layout(push_constant) uniform Push { SearchPush p; };

const int kMaxK = 64;

int found_index[kMaxK];
float found_d2[kMaxK];
int found;

// Offers the points of `cell` within the radius, unless the box of its points is beyond `bound`.
void VisitCell(ivec3 cell, vec3 q, float slack, int k_wanted) {
  uint mask = uint(p.size.y) - 1u;
  uint slot = CellHash(cell) & mask;
  ivec4 s = slots[slot];
  while (s.w != kGridNoOwner && !SameCell(s.xyz, cell)) {
    slot = (slot + 1u) & mask;
    s = slots[slot];
  }
  if (s.w == kGridNoOwner) return;
  uint begin = starts[slot];
  float bound = found == k_wanted ? found_d2[found - 1] : p.cell.w;
  if (BoxLowerBound2(boxes[2u * begin].xyz, boxes[2u * begin + 1u].xyz, q, slack) > bound) {
    return;
  }
  uint end = starts[slot + 1u];
  for (uint k = begin; k < end; ++k) {
    float d2 = Distance2(sorted_points[k].xyz, q);
    if (d2 > p.cell.w) continue;
    int j = int(order[k]);
    if (found == k_wanted && !Precedes(d2, j, found_d2[found - 1], found_index[found - 1])) {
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

void main() {
  int i = int(gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x +
              gl_GlobalInvocationID.x);
  if (i >= p.size.x) return;
  int k_wanted = p.size.z;
  float inv_cell = p.cell.x;
  float cell_size = p.cell.y;
  float radius = p.cell.z;
  vec3 q = queries[i].xyz;
  found = 0;
  if (!any(isnan(q)) && !any(isinf(q)) && QueryInRange(q, inv_cell)) {
    float slack = 0.001f * cell_size + 0.000001f * (abs(q.x) + abs(q.y) + abs(q.z));
    ivec3 own = CellOf(q, inv_cell);
    VisitCell(own, q, slack, k_wanted);
    ivec3 lo = CellOf(vec3(q.x - radius, q.y - radius, q.z - radius), inv_cell);
    ivec3 hi = CellOf(vec3(q.x + radius, q.y + radius, q.z + radius), inv_cell);
    for (int cz = lo.z; cz <= hi.z; ++cz) {
      for (int cy = lo.y; cy <= hi.y; ++cy) {
        for (int cx = lo.x; cx <= hi.x; ++cx) {
          ivec3 cell = ivec3(cx, cy, cz);
          if (SameCell(cell, own)) continue;
          float bound = found == k_wanted ? found_d2[found - 1] : p.cell.w;
          if (CellLowerBound2(cell, q, cell_size) > bound) continue;
          VisitCell(cell, q, slack, k_wanted);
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
