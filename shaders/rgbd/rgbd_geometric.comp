#version 450
// Point-to-plane residual rows (rgbd_alignment.h), one invocation per reference pixel:
// projective association of the warped reference point with the current pixel it lands on
// (nearest), rejected by point distance and normal angle; r = n_cur . (q - s_cur).
// Binding 0, 1: reference points, normals (vec4); 2, 3: current points, normals; 4, 5: rows;
// 6: residual and flag (vec2). Push: WarpPush (limits.x: max distance, limits.y: cos of the
// max normal angle). Dispatch: ceil(ref_w / wg.x) x ceil(ref_h / wg.y).
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/rgbd.glsl"
layout(std430, binding = 0) readonly buffer ReferencePoints { vec4 reference_points[]; };
layout(std430, binding = 1) readonly buffer ReferenceNormals { vec4 reference_normals[]; };
layout(std430, binding = 2) readonly buffer CurrentPoints { vec4 current_points[]; };
layout(std430, binding = 3) readonly buffer CurrentNormals { vec4 current_normals[]; };
layout(std430, binding = 4) writeonly buffer RowsA { vec4 rows_a[]; };
layout(std430, binding = 5) writeonly buffer RowsB { vec4 rows_b[]; };
layout(std430, binding = 6) writeonly buffer Residuals { vec2 residuals[]; };
layout(push_constant) uniform Push { WarpPush p; };

ResidualRow RowAt(int i) {
  vec4 point = reference_points[i];
  vec3 n_ref = vec3(reference_normals[i]);
  if (point.w == 0.0f || dot(n_ref, n_ref) == 0.0f) return NoResidual(kRowNoCandidate);
  vec3 q = TransformPoint(p.T_current_reference, vec3(point));
  if (q.z <= 0.0f) return NoResidual(kRowRejected);
  vec2 uv = Project(p.current_camera, q) + vec2(0.5f);
  if (!(uv.x >= 0.0f && uv.y >= 0.0f && uv.x < float(p.sizes.z) && uv.y < float(p.sizes.w))) {
    return NoResidual(kRowRejected);
  }
  int j = int(uv.y) * p.sizes.z + int(uv.x);
  vec4 s = current_points[j];
  vec3 n = vec3(current_normals[j]);
  vec3 d = q - vec3(s);
  bool matched = s.w != 0.0f && dot(n, n) != 0.0f && dot(d, d) <= p.limits.x * p.limits.x &&
                 dot(RotateVector(p.T_current_reference, n_ref), n) >= p.limits.y;
  return matched ? PointToPlaneRow(q, vec3(s), n) : NoResidual(kRowRejected);
}

void main() {
  ivec2 px = ivec2(gl_GlobalInvocationID.xy);
  if (px.x >= p.sizes.x || px.y >= p.sizes.y) return;
  int i = px.y * p.sizes.x + px.x;
  ResidualRow row = RowAt(i);
  rows_a[i] = row.translation_r;
  rows_b[i] = row.rotation_flag;
  residuals[i] = vec2(row.translation_r.w, row.rotation_flag.w);
}
