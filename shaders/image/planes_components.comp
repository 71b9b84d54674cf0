#version 450
// Stage 4 of plane extraction: 4-connected components of equal non-zero class as a union-find
// forest over pixel indices in which every parent pointer goes to a smaller index, so that each
// component ends as one tree whose root is its first pixel in raster order (Playne & Hawick,
// IEEE TPDS 29(6) 2018, union-find labelling; hooking by compare-and-swap and pointer jumping
// as in ECL-CC, Jaiganesh & Burtscher, HPDC 2018). The forest's shape depends on scheduling,
// its roots do not; the host numbers the roots in raster order (kernels/image/planes_vk.cpp).
// Two passes, one dispatch each, in one submit (push.size.w selects):
//   0 init: within a row segment each pixel points at the first pixel of its run there; a
//     segment's first pixel points at its left neighbour where that continues the run;
//   1 merge: each vertical same-class contact that starts an overlap of two runs joins the
//     two trees.
// Bindings: 0 classes (uint16, 2 per word, raster order), 1 parents (uint per pixel;
// 0xffffffff where the class is 0). Push: ComponentsPush. Dispatch: one invocation per row
// segment of push.size.z pixels, 1-D as planes_vote.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/planes_layout.h"
layout(std430, binding = 0) readonly buffer Classes { uint class_words[]; };
// Other invocations hook and shorten trees while this one walks them: every access must go to
// memory. A stale parent is still an ancestor, so plain loads and stores suffice besides the
// hook's compare-and-swap.
layout(std430, binding = 1) coherent volatile buffer Parents { uint parent[]; };
layout(push_constant) uniform Push { ComponentsPush p; };

const uint kNone = 0xffffffffu;

uint Segment() {
  return FoldedIndex();
}

uint HalfOf(uint word, uint i) { return (word >> (16u * (i & 1u))) & 0xffffu; }

// Root of x's tree; each node visited on the way is pointed at its grandparent (pointer
// jumping). Parents only ever move to ancestors, so concurrent walks and hooks stay valid.
uint Find(uint x) {
  uint current = parent[x];
  if (current == x) return x;
  uint previous = x;
  for (;;) {
    uint next = parent[current];
    if (next == current) return current;
    parent[previous] = next;
    previous = current;
    current = next;
  }
}

// Joins the trees of a and b: the larger root is hooked under the smaller one while it still
// is a root (compare-and-swap); if another invocation hooked it first, retry from there.
void Union(uint a, uint b) {
  for (;;) {
    a = Find(a);
    b = Find(b);
    if (a == b) return;
    if (a > b) {
      uint t = a;
      a = b;
      b = t;
    }
    uint old = atomicCompSwap(parent[b], b, a);
    if (old == b) return;
    b = old;
  }
}

void main() {
  uint w = uint(p.size.x), h = uint(p.size.y), span = uint(p.size.z);
  uint per_row = (w + span - 1u) / span;
  uint s = Segment();
  if (s >= per_row * h) return;
  uint v = s / per_row;
  uint u_begin = (s % per_row) * span;
  uint u_end = min(w, u_begin + span);
  uint row = v * w;
  // Class words are loaded once per two pixels (the lanes of a SIMD group walk different
  // segments, so each load is a gather); selects rather than branches for the same reason.
  uint word_at = kNone, word = 0u;
  uint left = 0u;
  if (u_begin > 0u) {
    word_at = (row + u_begin - 1u) >> 1;
    word = class_words[word_at];
    left = HalfOf(word, row + u_begin - 1u);
  }
  if (p.size.w == 0) {
    uint run = kNone;  // first pixel of the current run in this segment
    for (uint u = u_begin; u < u_end; ++u) {
      uint i = row + u;
      if ((i >> 1) != word_at) {
        word_at = i >> 1;
        word = class_words[word_at];
      }
      uint c = HalfOf(word, i);
      bool continues = c == left;
      uint target = continues ? (run == kNone ? i - 1u : run) : i;
      parent[i] = c == 0u ? kNone : target;
      run = continues && run != kNone ? run : i;
      left = c;
    }
    return;
  }
  if (v == 0u) return;
  // A contact (i, i - w) is redundant where (i - 1, i - 1 - w) is one of the same class: the
  // two runs are already joined there.
  uint up_at = kNone, up_word = 0u;
  uint up_left = 0u;
  if (u_begin > 0u) {
    up_at = (row - w + u_begin - 1u) >> 1;
    up_word = class_words[up_at];
    up_left = HalfOf(up_word, row - w + u_begin - 1u);
  }
  for (uint u = u_begin; u < u_end; ++u) {
    uint i = row + u;
    if ((i >> 1) != word_at) {
      word_at = i >> 1;
      word = class_words[word_at];
    }
    if (((i - w) >> 1) != up_at) {
      up_at = (i - w) >> 1;
      up_word = class_words[up_at];
    }
    uint c = HalfOf(word, i), up = HalfOf(up_word, i - w);
    if (c != 0u && up == c && !(left == c && up_left == c)) Union(i, i - w);
    left = c;
    up_left = up;
  }
}
