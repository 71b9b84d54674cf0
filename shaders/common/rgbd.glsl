// Per-pixel math of RGB-D frames and dense alignment (kernels/rgbd/rgbd_frame.h,
// kernels/rgbd/rgbd_alignment.h), shared by the rgbd_* shaders and the CPU twins. No buffer access
// here: callers fetch neighbours and pass values.
#ifndef VKSLAM_RGBD_GLSL
#define VKSLAM_RGBD_GLSL

#include "rgbd_layout.h"

// ---- Frames ---------------------------------------------------------------------------------

// ITU-R BT.601 luma of 8-bit R, G, B, scaled to [0, 1].
float Luma(uint r, uint g, uint b) {
  return (0.299f * float(r) + 0.587f * float(g) + 0.114f * float(b)) * (1.0f / 255.0f);
}

// Mean of the `count` (1, 2 or 4) values of a 2x2 block that exist (a level's odd last row or
// column); absent values are passed as 0.
float BlockMean(float a, float b, float c, float d, float count) {
  return (a + b + c + d) / count;
}

// Derivative along one axis from the neighbours `before` and `after` that lie `span` pixels
// apart (2 inside the image; 1 at a border, where the pixel itself stands in for the missing
// neighbour).
float Derivative(float before, float after, float span) { return (after - before) / span; }

// Weight of neighbour depth z_n at squared pixel distance d2 for centre depth z_c (both valid):
// Gaussian in image distance and in depth difference; 0 beyond the depth cut (a different
// surface) or where the neighbour is invalid.
float BilateralWeight(float z_c, float z_n, float d2, BilateralPush p) {
  float dz = z_n - z_c;
  bool used = z_n > 0.0f && abs(dz) <= p.weights.z;
  return used ? exp(-d2 * p.weights.x - dz * dz * p.weights.y) : 0.0f;
}

// ---- Warping --------------------------------------------------------------------------------

vec3 TransformPoint(vec3 p, WarpPush w) {
  return vec3(dot(vec3(w.rotation_row0), p) + w.rotation_row0.w,
              dot(vec3(w.rotation_row1), p) + w.rotation_row1.w,
              dot(vec3(w.rotation_row2), p) + w.rotation_row2.w);
}

vec3 RotateVector(vec3 n, WarpPush w) {
  return vec3(dot(vec3(w.rotation_row0), n), dot(vec3(w.rotation_row1), n),
              dot(vec3(w.rotation_row2), n));
}

// Pixel of camera point q (q.z > 0) under intrinsics k = (fx, fy, cx, cy).
vec2 ProjectPoint(vec3 q, vec4 k) {
  float inv_z = 1.0f / q.z;
  return vec2(k.x * q.x * inv_z + k.z, k.y * q.y * inv_z + k.w);
}

// Bilinear interpolation of the four pixels around a point, t = its fractional offset from
// the top-left one.
float Bilinear(float v00, float v10, float v01, float v11, vec2 t) {
  float top = v00 + t.x * (v10 - v00);
  float bottom = v01 + t.x * (v11 - v01);
  return top + t.y * (bottom - top);
}

// One residual and its Jacobian row with respect to delta = (v, w), the left perturbation of
// T_current_reference (kernels/core/normal_equations.h): j_translation = dr/dv, j_rotation = dr/dw.
// flag: 0 = no residual (not a candidate), 1 = candidate rejected, 2 = residual.
struct ResidualRow {
  vec4 translation_r;  // (dr/dv, r)
  vec4 rotation_flag;  // (dr/dw, flag)
};

ResidualRow NoResidual(float flag) {
  ResidualRow row;
  row.translation_r = vec4(0.0f);
  row.rotation_flag = vec4(0.0f, 0.0f, 0.0f, flag);
  return row;
}

// dr/ddelta = a^T [I, -[q]x] = (a, q x a) for a residual whose derivative with respect to the
// warped point q is a.
ResidualRow RowFromPointDerivative(vec3 a, vec3 q, float r) {
  ResidualRow row;
  row.translation_r = vec4(a, r);
  row.rotation_flag = vec4(cross(q, a), 2.0f);
  return row;
}

// Photometric residual r = I_cur(pi(q)) - I_ref(u) at warped point q (current camera frame),
// with the current image's intensity and gradient (per pixel) interpolated at pi(q):
// dr/dq = grad^T dpi/dq, dpi/dq = [fx / z, 0, -fx x / z^2; 0, fy / z, -fy y / z^2]
// (Kerl, Sturm, Cremers, ICRA 2013, eq. 6 and the chain rule after it).
ResidualRow PhotometricRow(vec3 q, float intensity_current, vec2 gradient, float intensity_reference,
                           vec4 k_current) {
  float inv_z = 1.0f / q.z;
  float gx = gradient.x * k_current.x * inv_z;
  float gy = gradient.y * k_current.y * inv_z;
  vec3 a = vec3(gx, gy, -(gx * q.x + gy * q.y) * inv_z);
  return RowFromPointDerivative(a, q, intensity_current - intensity_reference);
}

// Point-to-plane residual r = n . (q - s) of warped reference point q against the current
// frame's point s with unit normal n (KinectFusion's projective association): dr/dq = n.
ResidualRow PointToPlaneRow(vec3 q, vec3 s, vec3 n) {
  return RowFromPointDerivative(n, q, dot(n, q - s));
}

// ---- Robust weights and reductions ----------------------------------------------------------

// Weight of residual r under scale sigma2 (sigma^2): the IRLS weight rho'(r/sigma) / (r/sigma)
// divided by sigma^2, so terms in different units add in units of their own noise
// (kernels/rgbd/rgbd_alignment.h). loss 0: L2; 1: Huber with threshold k sigmas; 2: Student-t with
// nu degrees of freedom, w = (nu + 1) / (nu sigma^2 + r^2) (Kerl et al. 2013, eq. 14).
float RobustWeight(float r, float sigma2, ReducePush p) {
  int loss = int(p.weighting.x);
  float nu = p.weighting.y;
  float k = p.weighting.z;
  float a = abs(r);
  float huber_limit = k * sqrt(sigma2);
  float huber = a <= huber_limit ? 1.0f : huber_limit / a;
  float weight = loss == 2 ? (nu + 1.0f) * sigma2 / (nu * sigma2 + r * r) : (loss == 1 ? huber : 1.0f);
  return weight / sigma2;
}

// The robust cost 2 rho(r) whose IRLS weight RobustWeight is (w = rho'(r) / r), so cost,
// gradient and Gauss-Newton Hessian belong to one objective for a fixed sigma. L2: r^2 / sigma^2;
// Huber: a^2 for a = |r| / sigma <= k, else 2 k a - k^2; Student-t:
// (nu + 1) log(1 + r^2 / (nu sigma^2)).
float RobustCost(float r, float sigma2, ReducePush p) {
  int loss = int(p.weighting.x);
  float nu = p.weighting.y;
  float k = p.weighting.z;
  float a2 = r * r / sigma2;
  float a = sqrt(a2);
  float huber = a <= k ? a2 : 2.0f * k * a - k * k;
  return loss == 2 ? (nu + 1.0f) * log(1.0f + a2 / nu) : (loss == 1 ? huber : a2);
}

// One step of the Student-t scale fixed point (Kerl et al. 2013, eq. 15):
// sigma^2 <- mean over residuals of r^2 (nu + 1) / (nu + r^2 / sigma^2); this is one term of it.
float StudentTScaleTerm(float r, float sigma2, float nu) {
  float r2 = r * r;
  return r2 * (nu + 1.0f) * sigma2 / (nu * sigma2 + r2);
}

// The packed normal equations of kernels/core/normal_equations.h: the 21 upper-triangular entries of
// H row by row, the 6 of g, the cost, the residual count and the candidate count, as 8 vec4.
struct NormalSums {
  vec4 s0;  // H00 H01 H02 H03
  vec4 s1;  // H04 H05 H11 H12
  vec4 s2;  // H13 H14 H15 H22
  vec4 s3;  // H23 H24 H25 H33
  vec4 s4;  // H34 H35 H44 H45
  vec4 s5;  // H55 g0 g1 g2
  vec4 s6;  // g3 g4 g5 cost
  vec4 s7;  // residuals, candidates, 0, 0
};

NormalSums ZeroSums() {
  NormalSums s;
  s.s0 = vec4(0.0f);
  s.s1 = vec4(0.0f);
  s.s2 = vec4(0.0f);
  s.s3 = vec4(0.0f);
  s.s4 = vec4(0.0f);
  s.s5 = vec4(0.0f);
  s.s6 = vec4(0.0f);
  s.s7 = vec4(0.0f);
  return s;
}

NormalSums AddSums(NormalSums a, NormalSums b) {
  NormalSums s;
  s.s0 = a.s0 + b.s0;
  s.s1 = a.s1 + b.s1;
  s.s2 = a.s2 + b.s2;
  s.s3 = a.s3 + b.s3;
  s.s4 = a.s4 + b.s4;
  s.s5 = a.s5 + b.s5;
  s.s6 = a.s6 + b.s6;
  s.s7 = a.s7 + b.s7;
  return s;
}

// Adds residual row `row` with weight w and cost 2 rho (RobustWeight, RobustCost); rows with a
// flag below 2 only move the candidate count.
NormalSums AddResidual(NormalSums s, ResidualRow row, float w, float cost) {
  float used = row.rotation_flag.w == 2.0f ? 1.0f : 0.0f;
  float candidate = row.rotation_flag.w > 0.0f ? 1.0f : 0.0f;
  float ww = w * used;
  vec3 a = vec3(row.translation_r);
  vec3 b = vec3(row.rotation_flag);
  float r = row.translation_r.w;
  vec3 wa = ww * a;
  vec3 wb = ww * b;
  s.s0 = s.s0 + vec4(wa.x * a.x, wa.x * a.y, wa.x * a.z, wa.x * b.x);
  s.s1 = s.s1 + vec4(wa.x * b.y, wa.x * b.z, wa.y * a.y, wa.y * a.z);
  s.s2 = s.s2 + vec4(wa.y * b.x, wa.y * b.y, wa.y * b.z, wa.z * a.z);
  s.s3 = s.s3 + vec4(wa.z * b.x, wa.z * b.y, wa.z * b.z, wb.x * b.x);
  s.s4 = s.s4 + vec4(wb.x * b.y, wb.x * b.z, wb.y * b.y, wb.y * b.z);
  s.s5 = s.s5 + vec4(wb.z * b.z, wa.x * r, wa.y * r, wa.z * r);
  s.s6 = s.s6 + vec4(wb.x * r, wb.y * r, wb.z * r, used * cost);
  s.s7 = s.s7 + vec4(used, candidate, 0.0f, 0.0f);
  return s;
}

#endif
