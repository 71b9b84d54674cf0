#version 450
// Stage 6 of plane extraction: each pixel with a point takes the best-scoring plane among the
// labels in its (2 r + 1)^2 neighbourhood (distance within the depth tolerance, normal within
// the angle where the pixel has one; ties to the lower label); 0 if none qualifies.
// Bindings: 0 points (vec4), 1 normals (vec4), 2 valid flags (uint8, 4 per word), 3 labels
// (uint16, 2 per word), 4 planes (vec4 n, d), 5 labels out (uint16, 2 per word, raster order).
// Push: ReassignPush. Dispatch: one invocation per output word (2 pixels), 1-D as planes_vote.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/planes.glsl"
layout(std430, binding = 0) readonly buffer Points { vec4 points[]; };
layout(std430, binding = 1) readonly buffer Normals { vec4 normals[]; };
layout(std430, binding = 2) readonly buffer Valid { uint valid_words[]; };
layout(std430, binding = 3) readonly buffer Labels { uint label_words[]; };
layout(std430, binding = 4) readonly buffer Planes { vec4 planes[]; };
layout(std430, binding = 5) writeonly buffer Reassigned { uint out_words[]; };
layout(push_constant) uniform Push { ReassignPush p; };

int Word() {
  return int(FoldedIndex());
}

int LabelAt(int i) { return int((label_words[i >> 1] >> (16 * (i & 1))) & 0xffffu); }

// The label chosen for pixel i (same loop and tie rule as ReassignToPlanesCpu).
int Reassign(int i) {
  int w = p.size_planes.x, h = p.size_planes.y, radius = p.size_planes.w;
  int u = i % w, v = i / w;
  vec4 point4 = points[i];
  if (point4.w == 0.0f) return 0;
  vec3 point = point4.xyz;
  vec3 normal = normals[i].xyz;
  float has_normal = ((valid_words[i >> 2] >> (8 * (i & 3))) & 0xffu) != 0u ? 1.0f : 0.0f;
  float tolerance = DepthToleranceM(point.z, p.tolerance, p.limits.x, p.limits.z);
  float best = -1.0f;
  int best_label = 0;
  for (int dv = -radius; dv <= radius; ++dv) {
    int y = v + dv;
    if (y < 0 || y >= h) continue;
    for (int du = -radius; du <= radius; ++du) {
      int x = u + du;
      if (x < 0 || x >= w) continue;
      int label = LabelAt(y * w + x);
      if (label == 0 || label == best_label) continue;
      float s = PlaneScore(normal, has_normal, point, planes[label - 1], tolerance, p.limits.y);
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
  int n = p.size_planes.x * p.size_planes.y;
  int first = word * 2;
  if (first >= n) return;
  uint packed = uint(Reassign(first));
  if (first + 1 < n) packed |= uint(Reassign(first + 1)) << 16;
  out_words[word] = packed;
}
