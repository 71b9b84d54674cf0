#version 450
// Cross-product normals (normals.h, method a), one invocation per pixel.
// Binding 0: the caller's depth words (uint16 pairs or float bits); 1: points (vec4);
// 2: normals (vec4); 3: cell mask (uint8 per cell, 4 per word; read only when mask.cells.x = 1,
// then pixels of unset cells get their point and a zero normal).
// Push: NormalsPush, NormalsCellPush. Dispatch: ceil(width / wg.x) x ceil(height / wg.y).
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/normals.glsl"
layout(std430, binding = 0) readonly buffer Depth { uint depth_words[]; };
layout(std430, binding = 1) writeonly buffer Points { vec4 points[]; };
layout(std430, binding = 2) writeonly buffer Normals { vec4 normals[]; };
layout(std430, binding = 3) readonly buffer CellMask { uint mask_words[]; };
layout(push_constant) uniform Push {
  NormalsPush p;
  NormalsCellPush mask;
};
#include "glsl_only/normals_cell_mask.glsl"

float DepthAt(int u, int v) {
  bool inside = u >= 0 && v >= 0 && u < p.size_window.x && v < p.size_window.y;
  int i = v * p.size_window.x + u;
  int word = p.depth_format.z > 0.0f ? i : i >> 1;
  return inside ? RawDepthToMetres(depth_words[word], i, p) : 0.0f;
}

vec3 PointAt(int u, int v) {
  return Unproject(p.camera, vec2(u, v), DepthAt(u, v));
}

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= p.size_window.x || px.y >= p.size_window.y) return;
  int i = px.y * p.size_window.x + px.x;
  if (!CellWanted(px)) {
    vec3 c = PointAt(px.x, px.y);
    points[i] = c.z > 0.0f ? vec4(c, 1.0f) : vec4(0.0f);
    normals[i] = vec4(0.0f);
    return;
  }
  NormalResult r = CrossProductNormal(PointAt(px.x, px.y), PointAt(px.x - 1, px.y),
                                      PointAt(px.x + 1, px.y), PointAt(px.x, px.y - 1),
                                      PointAt(px.x, px.y + 1), p);
  points[i] = r.point;
  normals[i] = r.normal;
}
