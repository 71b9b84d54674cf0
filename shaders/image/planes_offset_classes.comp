#version 450
// Stage 3 of plane extraction: each pixel with a mode takes the peak of that mode whose offset
// is nearest in units of the pixel's depth tolerance (first best in list order); 0 if none.
// Bindings: 0 points (vec4), 1 mode image (uint8, 4 per word), 2 modes (vec4), 3 peaks (vec4:
// mode 1-based, offset m, 0, 0), 4 classes out (uint16 = 1 + peak or 0, 2 per word, raster).
// Push: OffsetClassPush. Dispatch: one invocation per output word (2 pixels), 1-D folded over
// x and y as planes_vote.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/planes.glsl"
layout(std430, binding = 0) readonly buffer Points { vec4 points[]; };
layout(std430, binding = 1) readonly buffer ModeImage { uint mode_words[]; };
layout(std430, binding = 2) readonly buffer Modes { vec4 modes[]; };
layout(std430, binding = 3) readonly buffer Peaks { vec4 peaks[]; };
layout(std430, binding = 4) writeonly buffer Classes { uint class_words[]; };
layout(push_constant) uniform Push { OffsetClassPush p; };

int Word() {
  return int(FoldedIndex());
}

void main() {
  int word = Word();
  int n = p.size_peaks.x * p.size_peaks.y;
  int first = word * 2;
  if (first >= n) return;
  uint packed = 0u;
  for (int k = 0; k < 2 && first + k < n; ++k) {
    int i = first + k;
    int m = int((mode_words[i >> 2] >> (8 * (i & 3))) & 0xffu);
    if (m == 0) continue;
    vec3 point = points[i].xyz;
    float d = PlaneOffset(modes[m - 1].xyz, point);
    float tolerance = DepthToleranceM(point.z, p.tolerance, p.tolerance_min.x, p.tolerance_min.y);
    float best = -1.0f;
    int best_j = -1;
    for (int j = 0; j < p.size_peaks.z; ++j) {
      vec4 peak = peaks[j];
      if (int(peak.x) != m) continue;
      float s = DistanceScore(d - peak.y, tolerance);
      if (s > best) {
        best = s;
        best_j = j;
      }
    }
    if (best_j >= 0) packed |= uint(best_j + 1) << (16 * k);
  }
  class_words[word] = packed;
}
