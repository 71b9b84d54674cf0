#version 450
// Exclusive prefix sum, step 1 of a level (kernels/search/spatial_grid_vk.cpp, RecordExclusiveScan):
// each group scans a block of 8 * gl_WorkGroupSize.x words in place and writes the block's
// total to sums[block]. Integer sums: the result does not depend on scheduling.
// Binding 0: scan words (data and block sums of every level). Push: ScanPush.
// Dispatch: one group per block, folded into rows of gl_NumWorkGroups.x groups.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/spatial_grid_layout.h"
layout(std430, binding = 0) buffer Scan { uint words[]; };
layout(push_constant) uniform Push { ScanPush p; };

const uint kItems = 8u;       // words per invocation
shared uint partial[256];     // one total per invocation (the host keeps groups <= 256)

void main() {
  uint block = FoldedGroupIndex();
  uint lane = gl_LocalInvocationID.x;
  uint lanes = gl_WorkGroupSize.x;
  uint count = uint(p.range.x);
  uint data = uint(p.range.y);
  // Groups past the last block (rows folded over y) do nothing: a uniform exit, before barriers.
  if (block * lanes * kItems >= count) return;
  uint first = block * lanes * kItems + lane * kItems;
  uint values[8];
  uint total = 0u;
  for (uint k = 0u; k < kItems; ++k) {
    uint i = first + k;
    values[k] = i < count ? words[data + i] : 0u;
    total += values[k];
  }
  partial[lane] = total;
  barrier();
  // Hillis-Steele inclusive scan of the invocation totals.
  for (uint offset = 1u; offset < lanes; offset <<= 1) {
    uint add = lane >= offset ? partial[lane - offset] : 0u;
    barrier();
    partial[lane] += add;
    barrier();
  }
  uint running = partial[lane] - total;
  for (uint k = 0u; k < kItems; ++k) {
    uint i = first + k;
    if (i < count) words[data + i] = running;
    running += values[k];
  }
  if (lane == lanes - 1u) words[uint(p.range.z) + block] = partial[lane];
}
