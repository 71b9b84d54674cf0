#version 450
// ICP's nearest search on the target's tree of boxes (kernels/search/point_tree_backends.h, built by the host
// with leaves of kDeviceTreeLeaf points and uploaded once per target), warm-started by the last
// search (the phases: common/nearest_phases.glsl). The CPU device (lavapipe) runs it: there the
// host that builds the tree is the processor that runs the device, and the tree searches
// faster than the grid (correspondence_nearest.comp, which GPUs run). The search is
// NearestInTree's (kernels/search/point_tree_cpu.cpp): from the warm start's leaf, climbing while the
// ball of the best distance leaves the cell, or without a start from the root.
// Bindings: 0 tree nodes (vec4 x 4: child boxes, packed sizes), 1 places (vec4 x 2: cell,
// parent, side; inner nodes then leaves), 2 leaf ranges (uvec2), 3 leaf of each target index
// (uint), 4 points in leaf order (vec4: x y z, target index bits), 5 target points by index
// (vec4), 6 source points (vec4), 7 pairs (int, -1 none: the last search's in, this one's out),
// 8 distance2 (float), 9 others2 (float, in and out), 10 queue (uint: count, then query
// indices). Push: NearestPush (size.y: the tree's inner nodes, 0 when it is one leaf).
// Dispatch: one invocation per source point, 1-D folded into rows.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/spatial_grid.glsl"
layout(std430, binding = 0) readonly buffer Nodes { vec4 nodes[]; };
layout(std430, binding = 1) readonly buffer Places { vec4 places[]; };
layout(std430, binding = 2) readonly buffer Leaves { uvec2 leaves[]; };
layout(std430, binding = 3) readonly buffer LeafOf { uint leaf_of[]; };
layout(std430, binding = 4) readonly buffer Columns { vec4 columns[]; };
layout(std430, binding = 5) readonly buffer TargetPoints { vec4 target_points[]; };
layout(std430, binding = 6) readonly buffer SourcePoints { vec4 source_points[]; };
layout(std430, binding = 7) buffer Pairs { int pairs[]; };
layout(std430, binding = 8) writeonly buffer Distance2s { float distance2[]; };
layout(std430, binding = 9) buffer Others2 { float others2[]; };
layout(std430, binding = 10) buffer Queue { uint queue[]; };
layout(push_constant) uniform Push { NearestPush p; };
#include "glsl_only/nearest_phases.glsl"

const uint kTreeNone = 0xffffffffu;
// A subtree of at most this many points is a leaf (the tree's leaf size).
const uint kTreeScanPoints = uint(kDeviceTreeLeaf);

float Bound(Search s) { return s.best >= 0 ? s.best_d2 : p.cell.w; }

// Offers the points at positions begin .. begin + count to the search.
void ScanRange(uint begin, uint count, vec3 q, inout Search s) {
  for (uint k = begin; k < begin + count; ++k) {
    vec4 c = columns[k];
    int j = int(floatBitsToUint(c.w));
    if (j == s.best) continue;  // the warm start's point met again
    float d2 = Distance2(vec3(c.x, c.y, c.z), q);
    if (d2 <= p.cell.w && (s.best < 0 || Precedes(d2, j, s.best_d2, s.best))) {
      if (s.best >= 0) s.others2 = min(s.others2, s.best_d2);
      s.best = j;
      s.best_d2 = d2;
    } else {
      s.others2 = min(s.others2, d2);
    }
  }
}

// Node n's child c: its box bound from q, its positions and (an inner child) its node index.
// nodes[4n ..]: (lo0, child1), (hi0, size0), (lo1, size1), (hi1, first0); child0 is n + 1.
float ChildBound(uint n, uint c, vec3 q, float slack) {
  vec4 lo = nodes[4u * n + 2u * c];
  vec4 hi = nodes[4u * n + 2u * c + 1u];
  return BoxLowerBound2(vec3(lo.x, lo.y, lo.z), vec3(hi.x, hi.y, hi.z), q, slack);
}
uint ChildSize(uint n, uint c) { return floatBitsToUint(nodes[4u * n + 1u + c].w); }
uint ChildFirst(uint n, uint c) {
  uint first = floatBitsToUint(nodes[4u * n + 3u].w);
  return c == 0u ? first : first + ChildSize(n, 0u);
}
uint ChildNode(uint n, uint c) { return c == 0u ? n + 1u : floatBitsToUint(nodes[4u * n].w); }

// The subtree under inner node `node`, nearer child first, skipping boxes beyond the bound.
void Descend(uint node, vec3 q, float slack, inout Search s) {
  uint pending[32];  // (node, child) pairs as 2 node + child: one per level
  float pending_bound[32];
  int top = 0;
  for (;;) {
    float b0 = ChildBound(node, 0u, q, slack);
    float b1 = ChildBound(node, 1u, q, slack);
    uint near = b1 < b0 ? 1u : 0u;
    uint far = 1u - near;
    float near_bound = near == 1u ? b1 : b0;
    float far_bound = near == 1u ? b0 : b1;
    if (far_bound <= Bound(s)) {
      pending[top] = 2u * node + far;
      pending_bound[top] = far_bound;
      ++top;
    } else {
      s.others2 = min(s.others2, far_bound);
    }
    bool descend = false;
    if (near_bound > Bound(s)) {
      s.others2 = min(s.others2, near_bound);
    } else if (ChildSize(node, near) <= kTreeScanPoints) {
      ScanRange(ChildFirst(node, near), ChildSize(node, near), q, s);
    } else {
      node = ChildNode(node, near);
      descend = true;
    }
    while (!descend && top > 0) {
      --top;
      uint n = pending[top] >> 1;
      uint c = pending[top] & 1u;
      if (pending_bound[top] > Bound(s)) {
        s.others2 = min(s.others2, pending_bound[top]);
      } else if (ChildSize(n, c) <= kTreeScanPoints) {
        ScanRange(ChildFirst(n, c), ChildSize(n, c), q, s);
      } else {
        node = ChildNode(n, c);
        descend = true;
      }
    }
    if (!descend) return;
  }
}

// The nearest target point within the radius of q, from `s` (the warm start or nothing).
void SearchNearest(vec3 q, inout Search s) {
  float slack = 0.000001f * (abs(q.x) + abs(q.y) + abs(q.z));
  s.others2 = uintBitsToFloat(0x7f800000u);  // every point is scanned or bounded
  uint node_count = uint(p.size.y);
  if (node_count == 0u) {  // one leaf
    ScanRange(0u, leaves[0].y, q, s);
    return;
  }
  if (s.best < 0) {
    Descend(0u, q, slack, s);
    return;
  }
  uint leaf = leaf_of[s.best];
  uvec2 range = leaves[leaf];
  ScanRange(range.x, range.y, q, s);
  uint place = node_count + leaf;
  for (;;) {
    vec4 lo = places[2u * place];
    vec4 hi = places[2u * place + 1u];
    float gap = min(min(min(q.x - lo.x, hi.x - q.x), min(q.y - lo.y, hi.y - q.y)),
                    min(q.z - lo.z, hi.z - q.z)) - slack;
    float outside2 = gap > 0.0f ? gap * gap : 0.0f;
    uint parent = floatBitsToUint(lo.w);
    if (outside2 > Bound(s) || parent == kTreeNone) {
      s.others2 = min(s.others2, outside2);
      return;
    }
    uint other = 1u - floatBitsToUint(hi.w);
    float b = ChildBound(parent, other, q, slack);
    if (b > Bound(s)) {
      s.others2 = min(s.others2, b);
    } else if (ChildSize(parent, other) <= kTreeScanPoints) {
      ScanRange(ChildFirst(parent, other), ChildSize(parent, other), q, s);
    } else {
      Descend(ChildNode(parent, other), q, slack, s);
    }
    place = parent;
  }
}

void main() { RunNearestPhase(); }
