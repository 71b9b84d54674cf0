#version 450
// ICP's nearest search on the device-built grid, warm-started by the last one (the phases:
// common/nearest_phases.glsl; both give exactly a cold search's answers). It serves GPUs;
// a CPU device (lavapipe) walks the host-built tree instead (correspondence_nearest_tree.comp).
// A search visits the query's own cell, then the rings of cells around it, skipping a cell when
// the box of its points (grid_cell_boxes.comp) is farther than the best so far.
// Bindings: 0 slots (ivec4), 1 scan words (starts), 2 order (uint), 3 sorted target points
// (vec4), 4 cell boxes (vec4 x 2 at each cell's first position), 5 target points by index
// (vec4), 6 source points (vec4), 7 pairs (int, -1 none: the last search's in, this one's out),
// 8 distance2 (float), 9 others2 (float, in and out), 10 queue (uint: count, then query
// indices). Push: NearestPush. Dispatch: one invocation per source point, 1-D folded into rows.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/spatial_grid.glsl"
layout(std430, binding = 0) readonly buffer Slots { ivec4 slots[]; };
layout(std430, binding = 1) readonly buffer Scan { uint starts[]; };
layout(std430, binding = 2) readonly buffer Order { uint order[]; };
layout(std430, binding = 3) readonly buffer Sorted { vec4 sorted_points[]; };
layout(std430, binding = 4) readonly buffer Boxes { vec4 boxes[]; };
layout(std430, binding = 5) readonly buffer TargetPoints { vec4 target_points[]; };
layout(std430, binding = 6) readonly buffer SourcePoints { vec4 source_points[]; };
layout(std430, binding = 7) buffer Pairs { int pairs[]; };
layout(std430, binding = 8) writeonly buffer Distance2s { float distance2[]; };
layout(std430, binding = 9) buffer Others2 { float others2[]; };
layout(std430, binding = 10) buffer Queue { uint queue[]; };
layout(push_constant) uniform Push { NearestPush p; };
#include "glsl_only/nearest_phases.glsl"

// Offers the points of `cell` to the search when the box of its points can beat the bound.
void VisitCell(ivec3 cell, vec3 q, float slack, inout Search s) {
  uint mask = uint(p.size.y) - 1u;
  uint slot = CellHash(cell) & mask;
  ivec4 entry = slots[slot];
  while (entry.w != kGridNoOwner && !SameCell(entry.xyz, cell)) {
    slot = (slot + 1u) & mask;
    entry = slots[slot];
  }
  if (entry.w == kGridNoOwner) return;
  uint begin = starts[slot];
  float bound = s.best >= 0 ? s.best_d2 : p.cell.w;
  float box = BoxLowerBound2(boxes[2u * begin].xyz, boxes[2u * begin + 1u].xyz, q, slack);
  if (box > bound) {
    s.others2 = min(s.others2, box);
    return;
  }
  uint end = starts[slot + 1u];
  for (uint k = begin; k < end; ++k) {
    int j = int(order[k]);
    if (j == s.best) continue;  // the warm start's point met again
    float d2 = Distance2(sorted_points[k].xyz, q);
    if (d2 <= p.cell.w && (s.best < 0 || Precedes(d2, j, s.best_d2, s.best))) {
      if (s.best >= 0) s.others2 = min(s.others2, s.best_d2);
      s.best = j;
      s.best_d2 = d2;
    } else {
      s.others2 = min(s.others2, d2);
    }
  }
}

// The nearest target point within the radius of q, from `s` (the warm start or nothing): the
// query's own cell, then the rings of cells around it (Chebyshev distance 1, 2, ... up to the
// rings that can hold a point within the radius), stopping at the first ring wholly beyond the
// best so far and skipping planes, rows and cells of a ring by their per-axis bounds, as the
// CPU twin does.
void SearchNearest(vec3 q, inout Search s) {
  float inv_cell = p.cell.x;
  float cell_size = p.cell.y;
  int rings = int(ceil(p.cell.z * inv_cell + 0.002f));
  float slack = 0.001f * cell_size + 0.000001f * (abs(q.x) + abs(q.y) + abs(q.z));
  ivec3 own = CellOf(q, inv_cell);
  vec3 below = vec3(q.x - float(own.x) * cell_size - slack, q.y - float(own.y) * cell_size - slack,
                    q.z - float(own.z) * cell_size - slack);
  vec3 above = vec3(float(own.x + 1) * cell_size - q.x - slack,
                    float(own.y + 1) * cell_size - q.y - slack,
                    float(own.z + 1) * cell_size - q.z - slack);
  // The nearest face of the own cell; ring r's cells are at least (r - 1) cells beyond it.
  float face = min(min(min(below.x, above.x), min(below.y, above.y)), min(below.z, above.z));
  float beyond = max(face + float(rings) * cell_size, 0.0f);  // every point past the rings
  s.others2 = beyond * beyond;
  VisitCell(own, q, slack, s);
  for (int r = 1; r <= rings; ++r) {
    float ring_gap = max(face + float(r - 1) * cell_size, 0.0f);
    float ring_bound = ring_gap * ring_gap;
    if (ring_bound > (s.best >= 0 ? s.best_d2 : p.cell.w)) {  // this ring and all beyond
      s.others2 = min(s.others2, ring_bound);
      break;
    }
    for (int dz = -r; dz <= r; ++dz) {
      float bz = AxisBound2(dz, below.z, above.z, cell_size);
      if (bz > (s.best >= 0 ? s.best_d2 : p.cell.w)) {
        s.others2 = min(s.others2, bz);
        continue;
      }
      bool z_face = dz == -r || dz == r;
      for (int dy = -r; dy <= r; ++dy) {
        float byz = bz + AxisBound2(dy, below.y, above.y, cell_size);
        if (byz > (s.best >= 0 ? s.best_d2 : p.cell.w)) {
          s.others2 = min(s.others2, byz);
          continue;
        }
        // Off the z and y faces only the two x faces belong to ring r.
        int step = z_face || dy == -r || dy == r ? 1 : 2 * r;
        for (int dx = -r; dx <= r; dx += step) {
          float bound = byz + AxisBound2(dx, below.x, above.x, cell_size);
          if (bound > (s.best >= 0 ? s.best_d2 : p.cell.w)) {
            s.others2 = min(s.others2, bound);
            continue;
          }
          VisitCell(ivec3(own.x + dx, own.y + dy, own.z + dz), q, slack, s);
        }
      }
    }
  }
}

void main() { RunNearestPhase(); }
