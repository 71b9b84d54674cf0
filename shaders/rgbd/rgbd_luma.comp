#version 450
// Intensity of an RGB frame: BT.601 luma in [0, 1] (rgbd_frame.h), one invocation per pixel.
// Binding 0: RGB bytes, 3 per pixel, packed 4 per word; 1: intensity (float).
// Push: ImageSizePush (size.xy). Dispatch: ceil(width / wg.x) x ceil(height / wg.y).
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/rgbd.glsl"
layout(std430, binding = 0) readonly buffer Rgb { uint rgb_words[]; };
layout(std430, binding = 1) writeonly buffer Intensity { float intensity[]; };
layout(push_constant) uniform Push { ImageSizePush p; };

uint ByteAt(uint i) { return (rgb_words[i >> 2] >> (8u * (i & 3u))) & 0xffu; }

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= p.size.x || px.y >= p.size.y) return;
  uint i = uint(px.y * p.size.x + px.x);
  intensity[i] = Luma(ByteAt(3u * i), ByteAt(3u * i + 1u), ByteAt(3u * i + 2u));
}
