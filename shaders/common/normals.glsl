// Per-pixel normal estimation math (kernels/normals.h), shared by the shaders and the CPU twin.
// Inputs are sanitized depths (0 = unusable); outputs follow the NormalMap convention. Written
// without branches on data so the CPU loop vectorizes and GPU lanes never diverge, and without
// swizzles (glm has none).
#ifndef VKSLAM_NORMALS_GLSL
#define VKSLAM_NORMALS_GLSL

#include "depth.glsl"
#include "normals_layout.h"

struct NormalResult {
  vec4 point;   // (x, y, z, 1) or 0
  vec4 normal;  // (n, curvature) or 0
};

// Method (a): cross product of central differences over the 4-neighbourhood, one-sided where
// one side fails the same-surface test.
NormalResult CrossProductNormal(vec2 uv, float zc, float zl, float zr, float zu, float zd,
                                NormalsPush p) {
  vec2 inv_focal = vec2(p.inv_focal_range.x, p.inv_focal_range.y);
  float jump = p.jump.x;
  bool l_ok = SameSurface(zc, zl, jump);
  bool r_ok = SameSurface(zc, zr, jump);
  bool u_ok = SameSurface(zc, zu, jump);
  bool d_ok = SameSurface(zc, zd, jump);
  vec3 c = Unproject(uv, zc, p.intrinsics, inv_focal);
  vec3 left = Unproject(uv - vec2(1.0f, 0.0f), zl, p.intrinsics, inv_focal);
  vec3 right = Unproject(uv + vec2(1.0f, 0.0f), zr, p.intrinsics, inv_focal);
  vec3 up = Unproject(uv - vec2(0.0f, 1.0f), zu, p.intrinsics, inv_focal);
  vec3 down = Unproject(uv + vec2(0.0f, 1.0f), zd, p.intrinsics, inv_focal);
  vec3 du = l_ok ? (r_ok ? right - left : c - left) : right - c;
  vec3 dv = u_ok ? (d_ok ? down - up : c - up) : down - c;
  // Image u runs along +x and v along +y, so dv x du points toward the camera (-z).
  vec3 n = cross(dv, du);
  float len2 = dot(n, n);
  bool ok = zc > 0.0f && (l_ok || r_ok) && (u_ok || d_ok) && len2 > 0.0f;
  n = n * inversesqrt(len2);
  n = dot(n, c) > 0.0f ? -n : n;
  bool all4 = l_ok && r_ok && u_ok && d_ok;
  float bend = abs(dot(n, (left + right) + (up + down) - 4.0f * c));
  float span = length(right - left) + length(down - up);
  float curvature = all4 ? bend / span : 0.0f;
  NormalResult r;
  r.point = zc > 0.0f ? vec4(c, 1.0f) : vec4(0.0f);
  r.normal = ok ? vec4(n, curvature) : vec4(0.0f);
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

WindowMoments AddWindowPixel(WindowMoments m, vec3 centre, float zc, vec2 uv, float z,
                             NormalsPush p) {
  bool ok = SameSurface(zc, z, p.jump.x);
  vec3 d = ok ? Unproject(uv, z, p.intrinsics, vec2(p.inv_focal_range.x, p.inv_focal_range.y)) - centre : vec3(0.0f);
  m.count += ok ? 1.0f : 0.0f;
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

// Closed-form eigen decomposition of a symmetric 3x3 matrix (a00 a01 a02; a11 a12; a22):
// trigonometric roots of the characteristic polynomial (Smith, CACM 1961) on the matrix scaled
// to unit max-norm, then the eigenvector as the largest cross product of two rows of A - l I.
SmallestEigen SmallestEigenSymmetric3(float a00, float a01, float a02, float a11, float a12,
                                      float a22) {
  float scale = max(max(max(abs(a00), abs(a11)), max(abs(a22), abs(a01))),
                    max(abs(a02), abs(a12)));
  scale = scale > 0.0f ? scale : 1.0f;
  float inv = 1.0f / scale;
  a00 *= inv; a01 *= inv; a02 *= inv; a11 *= inv; a12 *= inv; a22 *= inv;
  float q = (a00 + a11 + a22) * (1.0f / 3.0f);
  float b00 = a00 - q;
  float b11 = a11 - q;
  float b22 = a22 - q;
  float p2 = (b00 * b00 + b11 * b11 + b22 * b22 + 2.0f * (a01 * a01 + a02 * a02 + a12 * a12)) *
             (1.0f / 6.0f);
  float pp = sqrt(p2);
  float det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) +
              a02 * (a01 * a12 - b11 * a02);
  float half_det = pp > 0.0f ? det / (2.0f * p2 * pp) : 0.0f;
  float phi = acos(clamp(half_det, -1.0f, 1.0f)) * (1.0f / 3.0f);
  // The three roots are q + 2 p cos(phi + 2 pi k / 3); k = 1 gives the smallest.
  float lambda_min = q + 2.0f * pp * cos(phi + 2.09439510f);
  vec3 r0 = vec3(a00 - lambda_min, a01, a02);
  vec3 r1 = vec3(a01, a11 - lambda_min, a12);
  vec3 r2 = vec3(a02, a12, a22 - lambda_min);
  vec3 c01 = cross(r0, r1);
  vec3 c02 = cross(r0, r2);
  vec3 c12 = cross(r1, r2);
  float d01 = dot(c01, c01);
  float d02 = dot(c02, c02);
  float d12 = dot(c12, c12);
  vec3 best = d01 >= d02 ? (d01 >= d12 ? c01 : c12) : (d02 >= d12 ? c02 : c12);
  float best_len2 = max(max(d01, d02), d12);
  SmallestEigen e;
  e.vector = best_len2 > 0.0f ? best * inversesqrt(best_len2) : vec3(0.0f, 0.0f, 1.0f);
  e.value = max(lambda_min, 0.0f) * scale;
  e.trace = (a00 + a11 + a22) * scale;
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
  bool ok = zc > 0.0f && m.count >= float(p.size_window.w);
  NormalResult r;
  r.point = zc > 0.0f ? vec4(centre, 1.0f) : vec4(0.0f);
  r.normal = ok ? vec4(n, curvature) : vec4(0.0f);
  return r;
}

#endif
