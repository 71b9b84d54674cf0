#version 450
// Intensity gradient (dI/du, dI/dv) per pixel: central differences, one-sided at the borders
// (rgbd_frame.h). Binding 0: intensity; 1: gradient (vec2). Push: ImageSizePush (size.xy).
// Dispatch: ceil(width / wg.x) x ceil(height / wg.y).
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/rgbd.glsl"
layout(std430, binding = 0) readonly buffer Intensity { float intensity[]; };
layout(std430, binding = 1) writeonly buffer Gradient { vec2 gradient[]; };
layout(push_constant) uniform Push { ImageSizePush p; };

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  int w = p.size.x;
  int h = p.size.y;
  if (px.x >= w || px.y >= h) return;
  int left = max(px.x - 1, 0);
  int right = min(px.x + 1, w - 1);
  int up = max(px.y - 1, 0);
  int down = min(px.y + 1, h - 1);
  float du = Derivative(intensity[px.y * w + left], intensity[px.y * w + right], float(right - left));
  float dv = Derivative(intensity[up * w + px.x], intensity[down * w + px.x], float(down - up));
  gradient[px.y * w + px.x] = vec2(du, dv);
}
