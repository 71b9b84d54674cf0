// The search phases of ICP's warm nearest search (NearestPush::size.z), shared by its two
// shaders: correspondence_nearest.comp (the device-built grid) and
// correspondence_nearest_tree.comp (the host-built tree), which declare the buffers below and
// define SearchNearest.
// - kNearestSearchQueued searches the queries that correspondence_nearest_certify.comp queued,
//   starting from the last answer as the best so far; an indirect dispatch sized by
//   nearest_queue_groups.comp runs only their groups;
// - kNearestSearchAll searches every query from nothing.
// The queue (queue[0], queue[1]: counts, then one entry per query) holds the queries with a
// warm start from its front and those without one from its back: those are searched from
// nothing and take longer, and kept apart they leave fewer lanes of a subgroup idle while one
// lane searches (lavapipe, tree: bunny pair 178-184 -> 167 ms, TUM pair 192 -> 187 ms).
// Every search leaves, per query, others2: a lower bound of the squared distance to every
// target point other than its answer (or to every point when it has none). The CPU twin is the
// nearest mode of kernels/search/correspondences_cpu.cpp.
// Expects: p (NearestPush), target_points, source_points, pairs, distance2, others2, queue.
#ifndef VKSLAM_NEAREST_PHASES_GLSL
#define VKSLAM_NEAREST_PHASES_GLSL

#include "glsl_only/folded_index.glsl"

struct Search {
  int best;
  float best_d2;
  float others2;  // lower bound of the squared distance to every point but `best`
};

// The nearest target point within the radius of q, from `s` (the warm start or nothing); sets
// s.others2.
void SearchNearest(vec3 q, inout Search s);

// (Written with `phase` tested at each use: the same logic around one `queued` flag made
// lavapipe's tree search 5-10 % slower, bunny pair 158 -> 174 ms.)
void RunNearestPhase() {
  uint k = FoldedIndex();
  int phase = p.size.z;
  uint n = uint(p.size.x);
  if (phase == kNearestSearchQueued && k >= queue[0] + queue[1]) return;
  if (phase != kNearestSearchQueued && k >= n) return;
  int i = int(k);
  if (phase == kNearestSearchQueued) {
    i = int(k < queue[0] ? queue[2u + k] : queue[2u + n - 1u - (k - queue[0])]);
  }
  vec3 source = source_points[i].xyz;
  vec3 q = TransformPoint(p.T_target_source, source);
  bool usable = !any(isnan(q)) && !any(isinf(q)) && QueryInRange(q, p.cell.x);
  if (!usable) {  // (never queued)
    pairs[i] = -1;
    distance2[i] = 0.0f;
    others2[i] = 0.0f;
    return;
  }
  float radius2 = p.cell.w;
  Search s;
  s.best = -1;
  s.best_d2 = 0.0f;
  s.others2 = 0.0f;
  if (phase != kNearestSearchAll) {
    int last = pairs[i];
    if (last >= 0) {
      float d2 = Distance2(target_points[last].xyz, q);
      if (d2 <= radius2) {
        s.best = last;
        s.best_d2 = d2;
      }
    }
  }
  SearchNearest(q, s);
  pairs[i] = s.best;
  distance2[i] = s.best >= 0 ? s.best_d2 : 0.0f;
  others2[i] = s.others2;
}

#endif
