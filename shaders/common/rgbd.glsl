// Per-pixel math of RGB-D frames and dense alignment (kernels/rgbd/rgbd_frame.h,
// kernels/rgbd/rgbd_alignment.h), shared by the rgbd_* shaders and the CPU twins. No buffer access
// here: callers fetch neighbours and pass values.
#ifndef VKSLAM_RGBD_GLSL
#define VKSLAM_RGBD_GLSL

#include "rgbd_layout.h"
#include "camera.glsl"
#include "normal_equations.glsl"
#include "se3.glsl"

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

// Bilinear interpolation of the four pixels around a point, t = its fractional offset from
// the top-left one.
float Bilinear(float v00, float v10, float v01, float v11, vec2 t) {
  float top = v00 + t.x * (v10 - v00);
  float bottom = v01 + t.x * (v11 - v01);
  return top + t.y * (bottom - top);
}

// Photometric residual r = I_cur(pi(q)) - I_ref(u) at warped point q (current camera frame),
// with the current image's intensity and gradient (per pixel) interpolated at pi(q):
// dr/dq = grad^T dpi/dq, dpi/dq = [fx / z, 0, -fx x / z^2; 0, fy / z, -fy y / z^2]
// (Kerl, Sturm, Cremers, ICRA 2013, eq. 6 and the chain rule after it).
ResidualRow PhotometricRow(vec3 q, float intensity_current, vec2 gradient,
                           float intensity_reference, CameraLayout current_camera) {
  float inv_z = 1.0f / q.z;
  vec2 f = FocalLengths(current_camera);
  float gx = gradient.x * f.x * inv_z;
  float gy = gradient.y * f.y * inv_z;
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
// (kernels/rgbd/rgbd_alignment.h). kRobustL2; kRobustHuber with threshold k sigmas;
// kRobustStudentT with nu degrees of freedom, w = (nu + 1) / (nu sigma^2 + r^2) (Kerl et al.
// 2013, eq. 14).
float RobustWeight(float r, float sigma2, ReducePush p) {
  int loss = int(p.weighting.x);
  float nu = p.weighting.y;
  float k = p.weighting.z;
  float a = abs(r);
  float huber_limit = k * sqrt(sigma2);
  float huber = a <= huber_limit ? 1.0f : huber_limit / a;
  float weight = loss == kRobustStudentT ? (nu + 1.0f) * sigma2 / (nu * sigma2 + r * r)
                                         : (loss == kRobustHuber ? huber : 1.0f);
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
  return loss == kRobustStudentT ? (nu + 1.0f) * log(1.0f + a2 / nu)
                                 : (loss == kRobustHuber ? huber : a2);
}

// One step of the Student-t scale fixed point (Kerl et al. 2013, eq. 15):
// sigma^2 <- mean over residuals of r^2 (nu + 1) / (nu + r^2 / sigma^2); this is one term of it.
float StudentTScaleTerm(float r, float sigma2, float nu) {
  float r2 = r * r;
  return r2 * (nu + 1.0f) * sigma2 / (nu * sigma2 + r2);
}

#endif
