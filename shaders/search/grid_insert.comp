#version 450
// Spatial grid build, pass 2: inserts every point's cell into the open-addressing hash table
// (linear probing). A point claims an empty slot by compare-and-swap of its index into the
// slot's owner; on a collision it compares its cell with the cell of the slot's owner (from the
// read-only points, never from the slot being written). atomicMin leaves each slot owned by the
// lowest index of its cell, whatever the order; atomicAdd counts the cell's points and gives
// the point its rank within the cell (order-dependent; nothing downstream depends on it).
// Bindings: 0 points (vec4 xyz1), 1 slots (ivec4), 2 scan words (counts), 3 point slots
// (uvec2 slot, rank), 4 stats (uint occupied cells). Push: GridBuildPush.
// Dispatch: one invocation per point, 1-D folded into rows.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/spatial_grid.glsl"
layout(std430, binding = 0) readonly buffer Points { vec4 points[]; };
layout(std430, binding = 1) buffer Slots { ivec4 slots[]; };
layout(std430, binding = 2) buffer Scan { uint scan_words[]; };
layout(std430, binding = 3) writeonly buffer PointSlots { uvec2 point_slots[]; };
layout(std430, binding = 4) buffer Stats { uint stats[]; };
layout(push_constant) uniform Push { GridBuildPush p; };

void main() {
  int i = int(FoldedIndex());
  if (i >= p.size.x) return;
  float inv_cell = p.cell.x;
  ivec3 cell = CellOf(points[i].xyz, inv_cell);
  uint mask = uint(p.size.y) - 1u;
  uint slot = CellHash(cell) & mask;
  // The table has at least twice as many slots as points, so an empty slot is always ahead.
  for (;;) {
    int owner = atomicCompSwap(slots[slot].w, kGridNoOwner, i);
    if (owner == kGridNoOwner) {
      slots[slot].xyz = cell;
      atomicAdd(stats[0], 1u);
      break;
    }
    if (SameCell(CellOf(points[owner].xyz, inv_cell), cell)) {
      atomicMin(slots[slot].w, i);
      break;
    }
    slot = (slot + 1u) & mask;
  }
  uint rank = atomicAdd(scan_words[slot], 1u);
  point_slots[i] = uvec2(slot, rank);
}
