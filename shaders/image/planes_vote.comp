#version 450
// Stage 1 of plane extraction: votes each valid normal into the equal-area sphere histogram.
// Bindings: 0 normals (vec4 per pixel), 1 valid flags (uint8 per pixel, 4 per uint word),
// 2 bin counts (uint per bin, zeroed by the host; integer atomics, so the sums are exact).
// Push: SphereGridPush. Dispatch: one invocation per valid-flag word (4 pixels), 1-D index
// folded over x and y (see Word()), ceil(words / wg.x) groups in all.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/planes.glsl"
layout(std430, binding = 0) readonly buffer Normals { vec4 normals[]; };
layout(std430, binding = 1) readonly buffer Valid { uint valid_words[]; };
layout(std430, binding = 2) buffer Counts { uint counts[]; };
layout(push_constant) uniform Push { SphereGridPush p; };

// Linear word index: a row of groups spans x, further rows y (keeps groups per axis in limits).
int Word() {
  return int(FoldedIndex());
}

void main() {
  int word = Word();
  int n = p.size_grid.x * p.size_grid.y;
  int first = word * 4;
  if (first >= n) return;
  uint flags = valid_words[word];
  // Neighbouring pixels usually share a bin: add runs of equal bins with one atomic.
  int run_bin = -1;
  uint run = 0u;
  for (int k = 0; k < 4 && first + k < n; ++k) {
    if (((flags >> (8 * k)) & 0xffu) == 0u) continue;
    int bin = SphereBin(normals[first + k].xyz, p.size_grid.z, p.size_grid.w);
    if (bin != run_bin && run > 0u) atomicAdd(counts[run_bin], run), run = 0u;
    run_bin = bin;
    ++run;
  }
  if (run > 0u) atomicAdd(counts[run_bin], run);
}
