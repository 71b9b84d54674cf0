#version 450
// Correspondence search (kernels/search/correspondences.h): per source point, transformed by
// T_target_source, the best target point within the search radius among the grid cells that
// the radius box touches: nearest (mode 0), closest to the normal line (1) or nearest
// compatible (2); ties by target index. Bindings: 0 slots (ivec4), 1 scan words (starts),
// 2 order (uint), 3 sorted target points (vec4), 4 target normals (vec4), 5 target intensities
// (float), 6 source points (vec4), 7 source normals (vec4), 8 source intensities (float),
// 9 out index (int, -1 none), 10 out distance2 (float), 11 cell boxes (vec4 x 2 at each cell's
// first position, grid_cell_boxes.comp). Push: SearchPush.
// Dispatch: one invocation per source point, 1-D folded into rows.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/spatial_grid.glsl"
layout(std430, binding = 0) readonly buffer Slots { ivec4 slots[]; };
layout(std430, binding = 1) readonly buffer Scan { uint starts[]; };
layout(std430, binding = 2) readonly buffer Order { uint order[]; };
layout(std430, binding = 3) readonly buffer Sorted { vec4 sorted_points[]; };
layout(std430, binding = 4) readonly buffer TargetNormals { vec4 target_normals[]; };
layout(std430, binding = 5) readonly buffer TargetIntensities { float target_intensities[]; };
layout(std430, binding = 6) readonly buffer SourcePoints { vec4 source_points[]; };
layout(std430, binding = 7) readonly buffer SourceNormals { vec4 source_normals[]; };
layout(std430, binding = 8) readonly buffer SourceIntensities { float source_intensities[]; };
layout(std430, binding = 9) writeonly buffer OutIndex { int out_index[]; };
layout(std430, binding = 10) writeonly buffer OutDistance2 { float out_distance2[]; };
layout(std430, binding = 11) readonly buffer Boxes { vec4 boxes[]; };
layout(push_constant) uniform Push { SearchPush p; };

struct Best {
  int index;
  float key;
  float d2;
};

// Offers cell `cell`'s points within the radius to `best` (see main for the modes), unless the
// box of its points is beyond the bound (as the cell's extent is in main).
Best VisitCell(ivec3 cell, vec3 q, vec3 n, float source_intensity, Best best) {
  int mode = p.size.z;
  int flags = p.size.w;
  uint mask = uint(p.size.y) - 1u;
  uint slot = CellHash(cell) & mask;
  ivec4 s = slots[slot];
  while (s.w != kGridNoOwner && !SameCell(s.xyz, cell)) {
    slot = (slot + 1u) & mask;
    s = slots[slot];
  }
  if (s.w == kGridNoOwner) return best;
  uint begin = starts[slot];
  float slack = 0.001f * p.cell.y + 0.000001f * (abs(q.x) + abs(q.y) + abs(q.z));
  float bound = mode != kSearchNormalShooting && best.index >= 0 ? best.key : p.cell.w;
  if (BoxLowerBound2(boxes[2u * begin].xyz, boxes[2u * begin + 1u].xyz, q, slack) > bound) {
    return best;
  }
  uint end = starts[slot + 1u];
  for (uint k = begin; k < end; ++k) {
    vec3 t = sorted_points[k].xyz;
    float d2 = Distance2(t, q);
    if (d2 > p.cell.w) continue;
    int j = int(order[k]);
    float key = d2;
    if (mode == kSearchNormalShooting) {
      key = LineDistance2(t, q, n);
    } else if (mode == kSearchCompatible) {
      vec3 tn = (flags & kSearchTargetNormals) != 0 ? target_normals[j].xyz : vec3(0.0f);
      float ti = (flags & kSearchTargetIntensities) != 0 ? target_intensities[j] : 0.0f;
      if (!Compatible(tn, ti, n, source_intensity, flags, p.limits)) continue;
    }
    if (best.index < 0 || Precedes(key, j, best.key, best.index)) {
      best.index = j;
      best.key = key;
      best.d2 = d2;
    }
  }
  return best;
}

void main() {
  int i = int(FoldedIndex());
  if (i >= p.size.x) return;
  int mode = p.size.z;
  int flags = p.size.w;
  float inv_cell = p.cell.x;
  float cell_size = p.cell.y;
  float radius = p.cell.z;
  float radius2 = p.cell.w;
  vec3 q = TransformPoint(p.T_target_source, source_points[i].xyz);
  vec3 n = vec3(0.0f);
  if ((flags & kSearchSourceNormals) != 0) {
    n = RotateVector(p.T_target_source, source_normals[i].xyz);
  }
  float source_intensity = (flags & kSearchSourceIntensities) != 0 ? source_intensities[i] : 0.0f;
  Best best;
  best.index = -1;
  best.key = 0.0f;
  best.d2 = 0.0f;
  bool usable = !any(isnan(q)) && !any(isinf(q)) && QueryInRange(q, inv_cell) &&
                (mode != kSearchNormalShooting || Dot3(n, n) > 0.0f);
  if (usable) {
    // The query's own cell first, then the rest of the radius box, skipping cells that cannot
    // hold a better candidate (nearest and compatible rank by distance; normal shooting by the
    // distance to the line, which a cell's box does not bound).
    ivec3 own = CellOf(q, inv_cell);
    best = VisitCell(own, q, n, source_intensity, best);
    ivec3 lo = CellOf(vec3(q.x - radius, q.y - radius, q.z - radius), inv_cell);
    ivec3 hi = CellOf(vec3(q.x + radius, q.y + radius, q.z + radius), inv_cell);
    for (int cz = lo.z; cz <= hi.z; ++cz) {
      for (int cy = lo.y; cy <= hi.y; ++cy) {
        for (int cx = lo.x; cx <= hi.x; ++cx) {
          ivec3 cell = ivec3(cx, cy, cz);
          if (SameCell(cell, own)) continue;
          float bound = mode != kSearchNormalShooting && best.index >= 0 ? best.key : radius2;
          if (CellLowerBound2(cell, q, cell_size) > bound) continue;
          best = VisitCell(cell, q, n, source_intensity, best);
        }
      }
    }
  }
  out_index[i] = best.index;
  out_distance2[i] = best.index < 0 ? 0.0f : best.d2;
}
