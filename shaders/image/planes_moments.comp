#version 450
// Stage 5 of plane extraction: row slots of the moments of each label's points (planes.glsl,
// MomentSlot*). One invocation per image row walks it left to right and keeps the slot of the
// label it is in, so each (row, label) slot sums its pixels in raster order, as the CPU twin
// does. Only labels first + 1 .. first + chunk count in this dispatch (the host loops over
// chunks to bound the slot buffer); a label above the label count, at a pixel with a point,
// sets the error word.
// Bindings: 0 points (vec4), 1 labels (uint16, 2 per word, or uint32), 2 slots (4 vec4 per
// (row, chunk label), row-major; zeroed here), 3 error word.
// Push: MomentsPush. Dispatch: one invocation per row, 1-D as planes_vote.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/planes.glsl"
layout(std430, binding = 0) readonly buffer Points { vec4 points[]; };
layout(std430, binding = 1) readonly buffer Labels { uint label_words[]; };
layout(std430, binding = 2) buffer Slots { vec4 slots[]; };
layout(std430, binding = 3) buffer ErrorWord { uint error_word; };
layout(push_constant) uniform Push { MomentsPush p; };

// The label at pixel i; 32-bit labels beyond the int range come back negative (so invalid).
int LabelAt(int i) {
  if (p.shape.x != 0) return int(label_words[i]);
  return int((label_words[i >> 1] >> (16 * (i & 1))) & 0xffffu);
}

void main() {
  int v = int(FoldedIndex());
  int w = p.size.x, h = p.size.y, chunk = p.size.z, first = p.size.w;
  int count = p.shape.y;
  if (v >= h) return;
  int base = v * chunk * 4;
  for (int k = 0; k < chunk * 4; ++k) slots[base + k] = vec4(0.0f);
  int current = -1;
  vec4 s0 = vec4(0.0f), s1 = vec4(0.0f), s2 = vec4(0.0f), s3 = vec4(0.0f);
  for (int u = 0; u < w; ++u) {
    int i = v * w + u;
    int label = LabelAt(i);
    if (label == 0) continue;
    vec4 point4 = points[i];
    if (point4.w == 0.0f) continue;
    if (label < 0 || label > count) {
      atomicOr(error_word, 1u);
      continue;
    }
    int k = label - 1 - first;
    if (k < 0 || k >= chunk) continue;
    vec3 point = point4.xyz;
    if (k != current) {
      if (current >= 0) {
        int at = base + current * 4;
        slots[at] = s0;
        slots[at + 1] = s1;
        slots[at + 2] = s2;
        slots[at + 3] = s3;
      }
      current = k;
      int at = base + k * 4;
      s0 = slots[at];
      s1 = slots[at + 1];
      s2 = slots[at + 2];
      s3 = slots[at + 3];
      if (s0.w == 0.0f) {
        s0 = vec4(point.x, point.y, point.z, 0.0f);
        s3 = vec4(0.0f, 0.0f, float(u), float(u));
      }
    }
    vec3 q = point - vec3(s0.x, s0.y, s0.z);
    s0.w += 1.0f;
    s1 = MomentSlotLinear(s1, q);
    s2 = MomentSlotOuter(s2, q);
    s3 = MomentSlotRest(s3, q, float(u));
  }
  if (current >= 0) {
    int at = base + current * 4;
    slots[at] = s0;
    slots[at + 1] = s1;
    slots[at + 2] = s2;
    slots[at + 3] = s3;
  }
}
