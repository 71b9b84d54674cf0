#version 450
// Stage 2 of plane extraction: each valid normal takes the nearest mode within the angle
// (first best in list order, as the CPU twin), and the plane offset of its point along that
// mode is voted into the mode's offset histogram.
// Bindings: 0 points (vec4), 1 normals (vec4), 2 valid flags (uint8, 4 per word), 3 modes
// (vec4, xyz unit), 4 mode image out (uint8 = 1 + mode or 0, packed 4 per word, raster order),
// 5 offset counts, 6 their depth sums in cm (uint, modes x bins each, zeroed by the host;
// integer atomics).
// Push: ClusterPush. Dispatch: one invocation per output word (4 pixels), 1-D as planes_vote.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/planes.glsl"
layout(std430, binding = 0) readonly buffer Points { vec4 points[]; };
layout(std430, binding = 1) readonly buffer Normals { vec4 normals[]; };
layout(std430, binding = 2) readonly buffer Valid { uint valid_words[]; };
layout(std430, binding = 3) readonly buffer Modes { vec4 modes[]; };
layout(std430, binding = 4) writeonly buffer ModeImage { uint mode_words[]; };
layout(std430, binding = 5) buffer OffsetCounts { uint offset_counts[]; };
layout(std430, binding = 6) buffer OffsetDepths { uint offset_depth_cm[]; };
layout(push_constant) uniform Push { ClusterPush p; };

int Word() {
  return int(FoldedIndex());
}

void main() {
  int word = Word();
  int n = p.size_modes.x * p.size_modes.y;
  int first = word * 4;
  if (first >= n) return;
  int num_modes = p.size_modes.z, bins = p.size_modes.w;
  float cos_max = p.cluster_range.x, bin_m = p.cluster_range.y, lowest = p.cluster_range.z;
  uint flags = valid_words[word];
  uint packed = 0u;
  int run_index = -1;  // runs of equal histogram cells share one atomic (see planes_vote)
  uint run = 0u;
  uint run_cm = 0u;
  for (int k = 0; k < 4 && first + k < n; ++k) {
    if (((flags >> (8 * k)) & 0xffu) == 0u) continue;
    int i = first + k;
    vec3 normal = normals[i].xyz;
    float best = -1.0f;
    int best_k = -1;
    for (int m = 0; m < num_modes; ++m) {
      float s = ModeScore(normal, modes[m].xyz, cos_max);
      if (s > best) {
        best = s;
        best_k = m;
      }
    }
    if (best_k < 0) continue;
    packed |= uint(best_k + 1) << (8 * k);
    vec3 point = points[i].xyz;
    float d = PlaneOffset(modes[best_k].xyz, point);
    int cell = best_k * bins + OffsetBin(d, lowest, bin_m, bins);
    if (cell != run_index && run > 0u) {
      atomicAdd(offset_counts[run_index], run);
      atomicAdd(offset_depth_cm[run_index], run_cm);
      run = 0u;
      run_cm = 0u;
    }
    run_index = cell;
    ++run;
    run_cm += DepthCentimetres(point.z);
  }
  if (run > 0u) {
    atomicAdd(offset_counts[run_index], run);
    atomicAdd(offset_depth_cm[run_index], run_cm);
  }
  mode_words[word] = packed;
}
