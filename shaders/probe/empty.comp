#version 450
// Writes one word: the smallest real dispatch, used to measure the engine's round trip
// (record, submit, fence wait). Binding 0: uint buffer of >= 1 element. Dispatch: 1x1x1.
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(std430, binding = 0) writeonly buffer Out { uint words[]; };
void main() {
  if (gl_GlobalInvocationID.x == 0) words[0] = 1u;
}
