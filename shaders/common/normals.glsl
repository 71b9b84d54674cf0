// Per-pixel normal estimation math (kernels/image/normals.h), shared by the shaders and the CPU twin.
// Inputs are sanitized depths (0 = unusable); outputs follow the NormalMap convention. Written
// without branches on data so the CPU loop vectorizes and GPU lanes never diverge, and without
// swizzles (glm has none).
#ifndef VKSLAM_NORMALS_GLSL
#define VKSLAM_NORMALS_GLSL

#include "camera.glsl"
#include "depth.glsl"
#include "normals_layout.h"

// Sanitized depth (metres, 0 = unusable) of pixel i from the caller's raw words: one uint16 per
// half word, or float bits, as p.depth_format says.
float RawDepthToMetres(uint word, int i, NormalsPush p) {
  bool is_float = p.depth_format.z > 0.0f;
  uint raw = is_float ? word : (word >> uint(16 * (i & 1))) & 0xffffu;
  return SanitizedDepth(raw, is_float ? 1 : 0, p.depth_format.y,
                        vec2(p.depth_range.x, p.depth_range.y));
}

struct NormalResult {
  vec4 point;   // (x, y, z, 1) or 0
  vec4 normal;  // (n, curvature) or 0
};

// Method (a): cross product of central differences over the 4-neighbourhood, one-sided where
// one side fails the same-surface test. Inputs are the unprojected points of the pixel and its
// neighbours (Unproject of the sanitized depth; z = 0 where unusable), so a caller may compute
// each pixel's point once and share it between neighbours.
NormalResult CrossProductNormal(vec3 c, vec3 left, vec3 right, vec3 up, vec3 down,
                                NormalsPush p) {
  float jump = p.depth_format.x;
  float zc = c.z;
  float l_ok = Flag(SameSurface(zc, left.z, jump));
  float r_ok = Flag(SameSurface(zc, right.z, jump));
  float u_ok = Flag(SameSurface(zc, up.z, jump));
  float d_ok = Flag(SameSurface(zc, down.z, jump));
  vec3 du = l_ok > 0.0f ? (r_ok > 0.0f ? right - left : c - left) : right - c;
  vec3 dv = u_ok > 0.0f ? (d_ok > 0.0f ? down - up : c - up) : down - c;
  // Image u runs along +x and v along +y, so dv x du points toward the camera (-z).
  vec3 n = cross(dv, du);
  float len2 = dot(n, n);
  float ok = min(min(Flag(zc > 0.0f), Flag(len2 > 0.0f)), min(max(l_ok, r_ok), max(u_ok, d_ok)));
  float all4 = min(min(l_ok, r_ok), min(u_ok, d_ok));
  // One division serves the unit normal and the curvature (divisions and square roots are
  // most of this function's cost): inv = 1 / (|n| span), so 1 / |n| = span inv and
  // |unit . bend| / span = |n . bend| inv. Where curvature is undefined span may be 0: use 1.
  float span = all4 > 0.0f ? length(right - left) + length(down - up) : 1.0f;
  float inv = 1.0f / (sqrt(len2) * span);
  vec3 unit = n * (span * inv);
  vec3 facing = dot(n, c) > 0.0f ? -unit : unit;
  float bend = abs(dot(n, (left + right) + (up + down) - 4.0f * c));
  float curvature = all4 > 0.0f ? bend * inv : 0.0f;
  NormalResult r;
  r.point = zc > 0.0f ? vec4(c, 1.0f) : vec4(0.0f);
  r.normal = ok > 0.0f ? vec4(facing, curvature) : vec4(0.0f);
  return r;
}

// Method (b): running moments of a window's points, centred on the window's own pixel point
// (differences of nearby points keep float precision where raw squares would cancel).
struct WindowMoments {
  float count;
  vec3 sum;        // sum of d = p - centre
  vec3 sum_sq;     // sum of (dx dx, dy dy, dz dz)
  vec3 sum_cross;  // sum of (dx dy, dx dz, dy dz)
};

WindowMoments EmptyMoments() {
  WindowMoments m;
  m.count = 0.0f;
  m.sum = vec3(0.0f);
  m.sum_sq = vec3(0.0f);
  m.sum_cross = vec3(0.0f);
  return m;
}

// Adds one window pixel, given as its unprojected point (z = 0 where unusable).
WindowMoments AddWindowPoint(WindowMoments m, vec3 centre, vec3 point, NormalsPush p) {
  float ok = Flag(SameSurface(centre.z, point.z, p.depth_format.x));
  vec3 d = ok > 0.0f ? point - centre : vec3(0.0f);
  m.count += ok;
  m.sum += d;
  m.sum_sq += d * d;
  m.sum_cross += vec3(d.x * d.y, d.x * d.z, d.y * d.z);
  return m;
}

struct SmallestEigen {
  vec3 vector;    // unit eigenvector of the smallest eigenvalue
  float value;    // smallest eigenvalue (>= 0 up to rounding)
  float trace;    // sum of the eigenvalues
};

// cross() spelled out on copies: glm's takes references, which keeps these rows in memory in
// the CPU twin and stops the pixel loop vectorizing.
vec3 CrossByValue(vec3 a, vec3 b) {
  return vec3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

// One Newton step toward the smallest root of p(l) = -l^3 + c2 l^2 - c1 l + c0.
float CharacteristicNewtonStep(float lambda, float c2, float c1, float c0) {
  float f = ((c2 - lambda) * lambda - c1) * lambda + c0;  // p(lambda)
  float df = (2.0f * c2 - 3.0f * lambda) * lambda - c1;   // p'(lambda) < 0 below l0
  return df < 0.0f ? lambda - f / df : lambda;
}

// Smallest eigenpair of a symmetric positive semi-definite 3x3 matrix (a00 a01 a02; a11 a12;
// a22), closed form without transcendental functions, so both backends round alike (GPU sin,
// cos and acos are only accurate to ~1e-3): the characteristic polynomial
// p(l) = det(A - l I) = -l^3 + c2 l^2 - c1 l + c0 has only roots >= 0, and Newton's method
// started at l = 0 climbs monotonically to the smallest one; after the first step its relative
// error is about l0 / l1, then it converges quadratically, so a fixed 6 steps reach float
// precision wherever l0 < l1 / 3 (every surface-like window). The eigenvector is the largest
// cross product of two rows of A - l0 I. The matrix is scaled to unit max-norm first.
SmallestEigen SmallestEigenSymmetric3(float a00, float a01, float a02, float a11, float a12,
                                      float a22) {
  float scale = max(max(max(abs(a00), abs(a11)), max(abs(a22), abs(a01))),
                    max(abs(a02), abs(a12)));
  scale = scale > 0.0f ? scale : 1.0f;
  float inv = 1.0f / scale;
  a00 *= inv; a01 *= inv; a02 *= inv; a11 *= inv; a12 *= inv; a22 *= inv;
  float c2 = a00 + a11 + a22;
  float c1 = (a00 * a11 - a01 * a01) + (a00 * a22 - a02 * a02) + (a11 * a22 - a12 * a12);
  float c0 = a00 * (a11 * a22 - a12 * a12) - a01 * (a01 * a22 - a12 * a02) +
             a02 * (a01 * a12 - a11 * a02);
  // Six steps written out: a loop here would stay rolled in the CPU twin and stop it vectorizing.
  float lambda = CharacteristicNewtonStep(0.0f, c2, c1, c0);
  lambda = CharacteristicNewtonStep(lambda, c2, c1, c0);
  lambda = CharacteristicNewtonStep(lambda, c2, c1, c0);
  lambda = CharacteristicNewtonStep(lambda, c2, c1, c0);
  lambda = CharacteristicNewtonStep(lambda, c2, c1, c0);
  lambda = CharacteristicNewtonStep(lambda, c2, c1, c0);
  vec3 r0 = vec3(a00 - lambda, a01, a02);
  vec3 r1 = vec3(a01, a11 - lambda, a12);
  vec3 r2 = vec3(a02, a12, a22 - lambda);
  vec3 c01 = CrossByValue(r0, r1);
  vec3 c02 = CrossByValue(r0, r2);
  vec3 c12 = CrossByValue(r1, r2);
  float d01 = dot(c01, c01);
  float d02 = dot(c02, c02);
  float d12 = dot(c12, c12);
  // Pick the longest by weights that are exactly 1 for one candidate and 0 for the others
  // (a select among vectors makes GCC pick through memory, which does not vectorize).
  float w01 = min(Flag(d01 >= d02), Flag(d01 >= d12));
  float w02 = (1.0f - w01) * Flag(d02 >= d12);
  float w12 = 1.0f - w01 - w02;
  vec3 best = c01 * w01 + c02 * w02 + c12 * w12;
  float best_len2 = max(max(d01, d02), d12);
  SmallestEigen e;
  e.vector = best_len2 > 0.0f ? best * inversesqrt(best_len2) : vec3(0.0f, 0.0f, 1.0f);
  e.value = max(lambda, 0.0f) * scale;
  e.trace = c2 * scale;
  return e;
}

NormalResult CovarianceNormal(WindowMoments m, vec3 centre, float zc, NormalsPush p) {
  float inv_n = 1.0f / max(m.count, 1.0f);
  vec3 mean = m.sum * inv_n;
  vec3 sq = m.sum_sq * inv_n - mean * mean;
  vec3 cr = m.sum_cross * inv_n - vec3(mean.x * mean.y, mean.x * mean.z, mean.y * mean.z);
  SmallestEigen e = SmallestEigenSymmetric3(sq.x, cr.x, cr.y, sq.y, cr.z, sq.z);
  vec3 n = dot(e.vector, centre) > 0.0f ? -e.vector : e.vector;
  float curvature = e.trace > 0.0f ? min(e.value / e.trace, 1.0f / 3.0f) : 0.0f;
  float ok = min(Flag(zc > 0.0f), Flag(m.count >= float(p.size_window.w)));
  NormalResult r;
  r.point = zc > 0.0f ? vec4(centre, 1.0f) : vec4(0.0f);
  r.normal = ok > 0.0f ? vec4(n, curvature) : vec4(0.0f);
  return r;
}

#endif
