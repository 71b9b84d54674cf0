#version 450
// Stage 7 of plane extraction: full-resolution labels from the labels of the clustering level.
// Each full-resolution pixel with a point takes the best-scoring plane among the labels of the
// (2 r + 1)^2 coarse cells around its own cell (distance within the depth tolerance; the normal
// RefineNormalCheck picks within its angle; ties to the lower label); 0 if none qualifies.
// Bindings: 0 full points (vec4), 1 full normals (vec4), 2 full valid (uint8, 4 per word),
// 3 coarse normals (vec4), 4 coarse valid (uint8, 4 per word), 5 coarse labels (uint16, 2 per
// word), 6 planes (vec4 n, d), 7 labels out (uint16, 2 per word, raster order).
// Push: RefinePush. Dispatch: one invocation per output word (2 pixels), 1-D as planes_vote.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/planes.glsl"
layout(std430, binding = 0) readonly buffer Points { vec4 points[]; };
layout(std430, binding = 1) readonly buffer Normals { vec4 normals[]; };
layout(std430, binding = 2) readonly buffer Valid { uint valid_words[]; };
layout(std430, binding = 3) readonly buffer CoarseNormals { vec4 coarse_normals[]; };
layout(std430, binding = 4) readonly buffer CoarseValid { uint coarse_valid_words[]; };
layout(std430, binding = 5) readonly buffer CoarseLabels { uint label_words[]; };
layout(std430, binding = 6) readonly buffer Planes { vec4 planes[]; };
layout(std430, binding = 7) writeonly buffer Refined { uint out_words[]; };
layout(push_constant) uniform Push { RefinePush p; };

int Word() {
  return int(FoldedIndex());
}

int LabelAt(int i) { return int((label_words[i >> 1] >> (16 * (i & 1))) & 0xffffu); }
float ByteFlag(uint word, int i) { return ((word >> (8 * (i & 3))) & 0xffu) != 0u ? 1.0f : 0.0f; }

// The label chosen for full-resolution pixel i (same loop and tie rule as RefinePlaneLabelsCpu).
int Refine(int i) {
  int w = p.size.x, cw = p.size.z, ch = p.size.w;
  int level = p.shape.x, radius = p.shape.y;
  vec4 point4 = points[i];
  if (point4.w == 0.0f) return 0;
  int cu = min((i % w) >> level, cw - 1), cv = min((i / w) >> level, ch - 1);
  int c = cv * cw + cu;
  vec3 point = point4.xyz;
  vec4 check = RefineNormalCheck(normals[i].xyz, ByteFlag(valid_words[i >> 2], i),
                                 coarse_normals[c], ByteFlag(coarse_valid_words[c >> 2], c),
                                 p.limits.z, p.limits.y, p.limits.w, p.edge.x);
  float tolerance = DepthToleranceM(point.z, p.tolerance, p.limits.x, p.edge.y);
  float best = -1.0f;
  int best_label = 0;
  for (int dv = -radius; dv <= radius; ++dv) {
    int y = cv + dv;
    if (y < 0 || y >= ch) continue;
    for (int du = -radius; du <= radius; ++du) {
      int x = cu + du;
      if (x < 0 || x >= cw) continue;
      int label = LabelAt(y * cw + x);
      if (label == 0 || label == best_label) continue;
      float s = PlaneScore(check.xyz, 1.0f, point, planes[label - 1], tolerance, check.w);
      if (s > best || (s == best && s >= 0.0f && label < best_label)) {
        best = s;
        best_label = label;
      }
    }
  }
  return best >= 0.0f ? best_label : 0;
}

void main() {
  int word = Word();
  int n = p.size.x * p.size.y;
  int first = word * 2;
  if (first >= n) return;
  uint packed = uint(Refine(first));
  if (first + 1 < n) packed |= uint(Refine(first + 1)) << 16;
  out_words[word] = packed;
}
