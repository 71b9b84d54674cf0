#version 450
// The first phase of ICP's warm nearest search (its shaders: correspondence_nearest.comp on the
// device-built grid, correspondence_nearest_tree.comp on the host-built tree): keeps each
// query's last answer where it is certainly still the nearest after the query's motion
// (CertifiedLower, from the last search's others2) and queues every other query for
// kNearestSearchQueued. It reads no search structure, so it is small: on lavapipe this pass
// took 1.2-1.6 ms per TUM frame (33k queries) as a phase of the search shader, 0.7-1.2 ms on
// its own (with nearest_queue_groups).
// The queue (uint): [0], [1] counts, then one entry per query: those with a warm start fill it
// from its front, those without from its back (see common/nearest_phases.glsl); the counts of
// the queued search's indirect dispatch follow at [n + 2 ..] (nearest_queue_groups.comp).
// The CPU twin is the certificate of the nearest mode in kernels/search/correspondences_cpu.cpp.
// Bindings: 0 target points (vec4), 1 source points (vec4), 2 pairs (int, -1 none; kept for a
// certain query), 3 distance2 (float), 4 others2 (float, in and out), 5 queue.
// Push: NearestPush (size.x: the queries n). Dispatch: one invocation per query, 1-D folded
// into rows.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/spatial_grid.glsl"
layout(std430, binding = 0) readonly buffer TargetPoints { vec4 target_points[]; };
layout(std430, binding = 1) readonly buffer SourcePoints { vec4 source_points[]; };
layout(std430, binding = 2) buffer Pairs { int pairs[]; };
layout(std430, binding = 3) writeonly buffer Distance2s { float distance2[]; };
layout(std430, binding = 4) buffer Others2 { float others2[]; };
layout(std430, binding = 5) buffer Queue { uint queue[]; };
layout(push_constant) uniform Push { NearestPush p; };

void main() {
  uint k = FoldedIndex();
  uint n = uint(p.size.x);
  if (k >= n) return;
  int i = int(k);
  vec3 source = source_points[i].xyz;
  vec3 q = TransformPoint(p.T_target_source, source);
  bool usable = !any(isnan(q)) && !any(isinf(q)) && QueryInRange(q, p.cell.x);
  if (!usable) {  // never queued, no pair
    pairs[i] = -1;
    distance2[i] = 0.0f;
    others2[i] = 0.0f;
    return;
  }
  float radius2 = p.cell.w;
  int last = pairs[i];
  bool warm = false;
  float d2 = 0.0f;
  if (last >= 0) {
    d2 = Distance2(target_points[last].xyz, q);
    warm = d2 <= radius2;
  }
  vec3 motion = TransformPoint(p.motion, source);
  float lower = CertifiedLower(others2[i], sqrt(Dot3(motion, motion)), q, p.cell.y);
  bool certain = lower > 0.0f && (last >= 0 ? warm && sqrt(d2) < lower : lower * lower > radius2);
  if (certain) {  // the last answer stands (pairs[i] unchanged)
    distance2[i] = warm ? d2 : 0.0f;
    others2[i] = lower * lower;
  } else if (warm) {
    queue[2u + atomicAdd(queue[0], 1u)] = uint(i);
  } else {
    queue[2u + n - 1u - atomicAdd(queue[1], 1u)] = uint(i);
  }
}
