#version 450
// Converts raw depth to sanitized metres (0 = unusable), one invocation per pixel.
// Binding 0: input words (uint16 pairs packed little-endian, or float bits); binding 1: float
// metres out. Push: DepthConvertPush. Dispatch: ceil(width / wg.x) x ceil(height / wg.y).
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/depth_layout.h"
#include "common/depth.glsl"
layout(std430, binding = 0) readonly buffer Raw { uint raw_words[]; };
layout(std430, binding = 1) writeonly buffer Metres { float metres[]; };
layout(push_constant) uniform Push { DepthConvertPush p; };

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= p.size.x || px.y >= p.size.y) return;
  int i = px.y * p.size.x + px.x;
  uint raw = p.input_is_float != 0 ? raw_words[i] : (raw_words[i >> 1] >> (16 * (i & 1))) & 0xffffu;
  metres[i] = SanitizedDepth(raw, p.input_is_float, p.inv_depth_scale, p.depth_range);
}
