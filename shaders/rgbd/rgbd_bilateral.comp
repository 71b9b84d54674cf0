#version 450
// Bilateral filter of depth in metres (rgbd_frame.h), one invocation per pixel: the weighted
// mean of the valid window depths near the centre's; invalid pixels stay 0.
// Binding 0: depth in; 1: depth out. Push: BilateralPush.
// Dispatch: ceil(width / wg.x) x ceil(height / wg.y).
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/rgbd.glsl"
layout(std430, binding = 0) readonly buffer DepthIn { float depth_in[]; };
layout(std430, binding = 1) writeonly buffer DepthOut { float depth_out[]; };
layout(push_constant) uniform Push { BilateralPush p; };

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  int w = p.size_radius.x;
  int h = p.size_radius.y;
  int r = p.size_radius.z;
  if (px.x >= w || px.y >= h) return;
  float z_c = depth_in[px.y * w + px.x];
  float sum = 0.0f;
  float weights = 0.0f;
  for (int dv = -r; dv <= r; ++dv) {
    for (int du = -r; du <= r; ++du) {
      int u = px.x + du;
      int v = px.y + dv;
      bool inside = u >= 0 && v >= 0 && u < w && v < h;
      float z_n = inside ? depth_in[v * w + u] : 0.0f;
      float weight = BilateralWeight(z_c, z_n, float(du * du + dv * dv), p);
      sum += weight * z_n;
      weights += weight;
    }
  }
  depth_out[px.y * w + px.x] = z_c > 0.0f ? sum / weights : 0.0f;
}
