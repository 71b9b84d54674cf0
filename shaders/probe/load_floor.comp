#version 450
// The device's cost of one buffer read: every invocation reads `loads` vec4 from a small
// (cache-resident) buffer and writes one float, so the time is the reads' alone. The pattern
// (push.y) says whose address each read has: 0 the same for every invocation (uniform), 1 the
// invocation's own index onwards (contiguous across a subgroup), 2 a hash of it (scattered,
// as a tree search's reads are). A device that loads uniform or contiguous addresses at once
// is far faster at 0 and 1 than at 2; lavapipe (Mesa 22.3) reads each lane alone in all three.
// Bindings: 0 data (vec4, a power-of-two count), 1 out (float, one per invocation).
// Push: ivec4(data count, pattern, loads per invocation, unused). Dispatch: 1-D.
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(std430, binding = 0) readonly buffer Data { vec4 data[]; };
layout(std430, binding = 1) writeonly buffer Out { float sums[]; };
layout(push_constant) uniform Push { ivec4 size; } p;

void main() {
  uint i = gl_GlobalInvocationID.x;
  uint mask = uint(p.size.x) - 1u;
  int pattern = p.size.y;
  uint start = pattern == 0 ? 0u : (pattern == 1 ? i : i * 2654435761u);
  uint step = pattern == 2 ? 97u : 1u;
  float sum = 0.0f;
  for (int j = 0; j < p.size.z; ++j) {
    vec4 v = data[(start + uint(j) * step) & mask];
    sum += v.x * v.y + v.z;
  }
  sums[i] = sum;
}
