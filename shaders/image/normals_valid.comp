#version 450
// The valid flags of a normal map left on the device (NormalMap::valid: 1 where the normal is
// not zero; an invalid normal is exactly zero), for stages that read the map without it
// visiting the host. Binding 0: normals (vec4); 1: flags (uint8, 4 per word, raster order).
// Push: ivec4 (pixels, unused x3). Dispatch: one invocation per output word, 1-D, folded into
// rows of gl_NumWorkGroups.x groups.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
layout(std430, binding = 0) readonly buffer Normals { vec4 normals[]; };
layout(std430, binding = 1) writeonly buffer Valid { uint valid_words[]; };
layout(push_constant) uniform Push { ivec4 size; };

void main() {
  int word = int(FoldedIndex());
  int n = size.x;
  if (word * 4 >= n) return;
  uint packed = 0u;
  for (int k = 0; k < 4; ++k) {
    int i = word * 4 + k;
    if (i < n && any(notEqual(normals[i].xyz, vec3(0.0f)))) packed |= 1u << (8 * k);
  }
  valid_words[word] = packed;
}
