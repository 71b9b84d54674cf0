#version 450
// The workgroups of the queued nearest search (kNearestSearchQueued), from the counts the
// certify pass (correspondence_nearest_certify.comp) left in the queue, for an indirect
// dispatch: the search then runs only the queued queries' groups. Dispatched over every query
// instead, the groups past the queue returned at once but cost lavapipe 0.9 ms per TUM frame.
// Counts over the most groups in x fold into rows (the search's index is row-major).
// Bindings: 0 queue (uint: [0] + [1] queued queries; writes [n + 2], [n + 3], [n + 4]: the
// groups in x, y, z). Push: QueueGroupsPush. Dispatch: one workgroup of one invocation.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/spatial_grid_layout.h"
layout(std430, binding = 0) buffer Queue { uint queue[]; };
layout(push_constant) uniform Push { QueueGroupsPush p; };

void main() {
  uint n = uint(p.size.x);
  uint group_size = uint(p.size.y);
  uint most_x = uint(p.size.z);
  uint groups = (queue[0] + queue[1] + group_size - 1u) / group_size;
  uint x = min(groups, most_x);
  queue[n + 2u] = x;
  queue[n + 3u] = x == 0u ? 1u : (groups + x - 1u) / x;
  queue[n + 4u] = 1u;
}
