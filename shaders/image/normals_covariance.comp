#version 450
// Windowed-covariance normals (normals.h, method b), k x k window, k = 2 r + 1, r = spec constant
// 3 (= the push radius). The group fills a shared tile with its block's sanitized depths + halo;
// each invocation then computes a column of kRows (spec constant 4) pixels from registers.
// Binding 0: depth words (uint16 pairs or float bits); 1: points (vec4); 2: normals (vec4);
// 3: cell mask (uint8 per cell, 4 per word; read only when mask.cells.x = 1, then pixels of
// unset cells get their point and a zero normal). Push: NormalsPush, NormalsCellPush.
// Dispatch: ceil(width / wg.x) x ceil(height / (wg.y * kRows)).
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
layout(constant_id = 3) const int kWindowRadius = 2;
layout(constant_id = 4) const int kRows = 1;
const int kSpan = 2 * kWindowRadius + 1;
const int kTileWidth = int(gl_WorkGroupSize.x) + 2 * kWindowRadius;
const int kTileHeight = int(gl_WorkGroupSize.y) * kRows + 2 * kWindowRadius;
// Sanitized depth (metres, 0 = unusable or outside the image) of the group's pixels + halo.
shared float tile_depth[kTileWidth * kTileHeight];

float DepthAt(int u, int v) {
  bool inside = u >= 0 && v >= 0 && u < p.size_window.x && v < p.size_window.y;
  int i = v * p.size_window.x + u;
  int word = p.depth_format.z > 0.0f ? i : i >> 1;
  return inside ? RawDepthToMetres(depth_words[word], i, p) : 0.0f;
}

void main() {
  const int r = kWindowRadius;
  ivec2 tile_origin =
      ivec2(gl_WorkGroupID.xy * gl_WorkGroupSize.xy * uvec2(1, kRows)) - ivec2(r);
  const int group_size = int(gl_WorkGroupSize.x * gl_WorkGroupSize.y);
  for (int t = int(gl_LocalInvocationIndex); t < kTileWidth * kTileHeight; t += group_size) {
    tile_depth[t] = DepthAt(tile_origin.x + t % kTileWidth, tile_origin.y + t / kTileWidth);
  }
  barrier();

  // Tile coordinates of the top-left corner of this column's first window.
  ivec2 corner = ivec2(gl_LocalInvocationID.x, gl_LocalInvocationID.y * kRows);
  // Shared reads are per-lane loops on CPU devices: read each depth of the column's windows
  // once into registers (the loops unroll, so the indices are constants).
  float z[(kRows + 2 * kWindowRadius) * kSpan];
  for (int row = 0; row < kRows + 2 * r; ++row) {
    for (int col = 0; col < kSpan; ++col) {
      z[row * kSpan + col] = tile_depth[(corner.y + row) * kTileWidth + corner.x + col];
    }
  }
  for (int k = 0; k < kRows; ++k) {
    ivec2 px = tile_origin + corner + ivec2(r, r + k);
    if (px.x >= p.size_window.x || px.y >= p.size_window.y) continue;
    float zc = z[(k + r) * kSpan + r];
    vec3 centre = Unproject(p.camera, vec2(px), zc);
    int i = px.y * p.size_window.x + px.x;
    if (!CellWanted(px)) {
      points[i] = zc > 0.0f ? vec4(centre, 1.0f) : vec4(0.0f);
      normals[i] = vec4(0.0f);
      continue;
    }
    WindowMoments m = EmptyMoments();
    for (int dv = -r; dv <= r; ++dv) {
      for (int du = -r; du <= r; ++du) {
        vec3 point = Unproject(p.camera, vec2(px.x + du, px.y + dv),
                               z[(k + r + dv) * kSpan + r + du]);
        m = AddWindowPoint(m, centre, point, p);
      }
    }
    NormalResult result = CovarianceNormal(m, centre, zc, p);
    points[i] = result.point;
    normals[i] = result.normal;
  }
}
