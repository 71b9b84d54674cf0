#version 450
// Spatial grid, for the warm nearest search: the bounding box of each occupied cell's points,
// stored at the position of the cell's first point (boxes[2 start] = lo, boxes[2 start + 1] =
// hi, w unused), so a search that found the cell's slot finds its box without another table.
// Bindings: 0 slots (ivec4), 1 scan words (starts), 2 sorted points (vec4), 3 boxes (vec4 x 2
// per position). Push: GridBuildPush. Dispatch: one invocation per table slot, 1-D folded into
// rows.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/spatial_grid.glsl"
layout(std430, binding = 0) readonly buffer Slots { ivec4 slots[]; };
layout(std430, binding = 1) readonly buffer Scan { uint starts[]; };
layout(std430, binding = 2) readonly buffer Sorted { vec4 sorted_points[]; };
layout(std430, binding = 3) writeonly buffer Boxes { vec4 boxes[]; };
layout(push_constant) uniform Push { GridBuildPush p; };

void main() {
  uint slot = FoldedIndex();
  if (slot >= uint(p.size.y) || slots[slot].w == kGridNoOwner) return;
  uint begin = starts[slot];
  uint end = starts[slot + 1u];
  vec3 lo = sorted_points[begin].xyz;
  vec3 hi = lo;
  for (uint k = begin + 1u; k < end; ++k) {
    vec3 t = sorted_points[k].xyz;
    lo = min(lo, t);
    hi = max(hi, t);
  }
  boxes[2u * begin] = vec4(lo, 0.0f);
  boxes[2u * begin + 1u] = vec4(hi, 0.0f);
}
