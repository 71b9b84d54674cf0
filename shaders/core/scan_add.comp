#version 450
// Exclusive prefix sum, step 2 of a level: adds to each word of block b the scanned total of
// the blocks before it (sums[b], already scanned by the next level).
// Binding 0: scan words. Push: ScanPush (range.w: words per block).
// Dispatch: one invocation per word, 1-D folded into rows.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/spatial_grid_layout.h"
layout(std430, binding = 0) buffer Scan { uint words[]; };
layout(push_constant) uniform Push { ScanPush p; };

void main() {
  uint i = FoldedIndex();
  if (i >= uint(p.range.x)) return;
  uint block = i / uint(p.range.w);
  words[uint(p.range.y) + i] += words[uint(p.range.z) + block];
}
