#version 450
// k nearest target points within a radius (kernels/search/correspondences.h, FindKNearest): per
// query, the k smallest (distance2, index) pairs among the grid cells the radius box touches,
// kept sorted by insertion: the query's own cell first, then the rings of cells around it,
// skipping a cell when its extent or the box of its points (grid_cell_boxes.comp) is beyond the
// k-th distance so far (the CPU twin, FindKNearestCpu, walks the radius box: the same cells
// that can matter, so the same answers). Bindings: 0 slots (ivec4), 1 scan words (starts), 2 order (uint), 3 sorted
// target points (vec4), 4 queries (vec4), 5 out indices (int, k per query, -1 padded), 6 out
// distance2 (float, k per query, 0 padded), 7 cell boxes (vec4 x 2 at each cell's first
// position). Push: SearchPush (rows unused, size.z = k <= 64). Dispatch: one invocation per
// query, 1-D folded into rows.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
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
  int i = int(FoldedIndex());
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
    // Then the rings of cells around it, up to those that can hold a point within the radius,
    // stopping at the first ring wholly beyond the k-th distance so far (or the radius), and
    // skipping planes, rows and cells of a ring by their per-axis bounds.
    int rings = int(ceil(radius * inv_cell + 0.002f));
    vec3 below = vec3(q.x - float(own.x) * cell_size - slack,
                      q.y - float(own.y) * cell_size - slack,
                      q.z - float(own.z) * cell_size - slack);
    vec3 above = vec3(float(own.x + 1) * cell_size - q.x - slack,
                      float(own.y + 1) * cell_size - q.y - slack,
                      float(own.z + 1) * cell_size - q.z - slack);
    float face = min(min(min(below.x, above.x), min(below.y, above.y)), min(below.z, above.z));
    for (int r = 1; r <= rings; ++r) {
      float ring_gap = max(face + float(r - 1) * cell_size, 0.0f);
      if (ring_gap * ring_gap > (found == k_wanted ? found_d2[found - 1] : p.cell.w)) break;
      for (int dz = -r; dz <= r; ++dz) {
        float bz = AxisBound2(dz, below.z, above.z, cell_size);
        if (bz > (found == k_wanted ? found_d2[found - 1] : p.cell.w)) continue;
        bool z_face = dz == -r || dz == r;
        for (int dy = -r; dy <= r; ++dy) {
          float byz = bz + AxisBound2(dy, below.y, above.y, cell_size);
          if (byz > (found == k_wanted ? found_d2[found - 1] : p.cell.w)) continue;
          // Off the z and y faces only the two x faces belong to ring r.
          int step = z_face || dy == -r || dy == r ? 1 : 2 * r;
          for (int dx = -r; dx <= r; dx += step) {
            float bound = byz + AxisBound2(dx, below.x, above.x, cell_size);
            if (bound > (found == k_wanted ? found_d2[found - 1] : p.cell.w)) continue;
            VisitCell(ivec3(own.x + dx, own.y + dy, own.z + dz), q, slack, k_wanted);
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
