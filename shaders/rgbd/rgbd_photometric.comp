#version 450
// Photometric residual rows (rgbd_alignment.h), one invocation per reference pixel: the
// reference point warped by T_current_reference, projected, the current intensity and
// gradient interpolated there (bilinear; the four pixels must lie inside), r = I_cur - I_ref.
// Binding 0: reference points (vec4, w = 1 where valid); 1: reference intensity; 2: current
// intensity; 3: current gradient (vec2); 4, 5: rows (ResidualRow's two vec4); 6: residual and
// flag (vec2) for the scale estimate. Push: WarpPush.
// Dispatch: ceil(ref_w / wg.x) x ceil(ref_h / wg.y).
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/rgbd.glsl"
layout(std430, binding = 0) readonly buffer ReferencePoints { vec4 reference_points[]; };
layout(std430, binding = 1) readonly buffer ReferenceIntensity { float reference_intensity[]; };
layout(std430, binding = 2) readonly buffer CurrentIntensity { float current_intensity[]; };
layout(std430, binding = 3) readonly buffer CurrentGradient { vec2 current_gradient[]; };
layout(std430, binding = 4) writeonly buffer RowsA { vec4 rows_a[]; };
layout(std430, binding = 5) writeonly buffer RowsB { vec4 rows_b[]; };
layout(std430, binding = 6) writeonly buffer Residuals { vec2 residuals[]; };
layout(push_constant) uniform Push { WarpPush p; };

ResidualRow RowAt(int i) {
  vec4 point = reference_points[i];
  if (point.w == 0.0f) return NoResidual(kRowNoCandidate);
  vec3 q = TransformPoint(p.T_current_reference, vec3(point));
  if (q.z <= 0.0f) return NoResidual(kRowRejected);
  vec2 uv = Project(p.current_camera, q);
  int w = p.sizes.z;
  // Ordered comparisons only: a NaN pixel position is rejected too.
  if (!(uv.x >= 0.0f && uv.y >= 0.0f && uv.x < float(w - 1) && uv.y < float(p.sizes.w - 1))) {
    return NoResidual(kRowRejected);
  }
  ivec2 c = ivec2(floor(uv));
  vec2 t = uv - vec2(c);
  int j = c.y * w + c.x;
  float intensity = Bilinear(current_intensity[j], current_intensity[j + 1],
                             current_intensity[j + w], current_intensity[j + w + 1], t);
  vec2 g00 = current_gradient[j];
  vec2 g10 = current_gradient[j + 1];
  vec2 g01 = current_gradient[j + w];
  vec2 g11 = current_gradient[j + w + 1];
  vec2 gradient = vec2(Bilinear(g00.x, g10.x, g01.x, g11.x, t), Bilinear(g00.y, g10.y, g01.y, g11.y, t));
  return PhotometricRow(q, intensity, gradient, reference_intensity[i], p.current_camera);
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
