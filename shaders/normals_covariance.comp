#version 450
// Windowed-covariance normals (normals.h, method b), one invocation per pixel, k x k window
// with k = 2 r + 1; r is specialization constant 3 (so the compiler unrolls the window) and
// must equal the push constants' radius.
// Binding 0: the caller's depth words (uint16 pairs or float bits); 1: points (vec4);
// 2: normals (vec4).
// Push: NormalsPush. Dispatch: ceil(width / wg.x) x ceil(height / wg.y).
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/normals.glsl"
layout(std430, binding = 0) readonly buffer Depth { uint depth_words[]; };
layout(std430, binding = 1) writeonly buffer Points { vec4 points[]; };
layout(std430, binding = 2) writeonly buffer Normals { vec4 normals[]; };
layout(push_constant) uniform Push { NormalsPush p; };
layout(constant_id = 3) const int kWindowRadius = 2;

float DepthAt(int u, int v) {
  bool inside = u >= 0 && v >= 0 && u < p.size_window.x && v < p.size_window.y;
  int i = v * p.size_window.x + u;
  int word = p.depth_format.z > 0.0f ? i : i >> 1;
  return inside ? RawDepthToMetres(depth_words[word], i, p) : 0.0f;
}

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= p.size_window.x || px.y >= p.size_window.y) return;
  float zc = DepthAt(px.x, px.y);
  vec3 centre = Unproject(vec2(px), zc, p.intrinsics, vec2(p.inv_focal_range.x, p.inv_focal_range.y));
  const int r = kWindowRadius;
  WindowMoments m = EmptyMoments();
  for (int dv = -r; dv <= r; ++dv) {
    for (int du = -r; du <= r; ++du) {
      int u = px.x + du;
      int v = px.y + dv;
      vec3 point = Unproject(vec2(u, v), DepthAt(u, v), p.intrinsics,
                             vec2(p.inv_focal_range.x, p.inv_focal_range.y));
      m = AddWindowPoint(m, centre, point, p);
    }
  }
  NormalResult result = CovarianceNormal(m, centre, zc, p);
  int i = px.y * p.size_window.x + px.x;
  points[i] = result.point;
  normals[i] = result.normal;
}
