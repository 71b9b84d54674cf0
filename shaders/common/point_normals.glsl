// Per-point k-NN normal and GICP covariance math (kernels/points/point_normals.h), shared by
// point_normals.comp and kernels/points/point_normals_cpu.cpp. The caller loops over a point's
// neighbour list twice: AddToMean for every entry, then AddToScatter with the finished mean, so
// the covariance is the centred second moment (two passes: no E[d d^T] - mean mean^T
// cancellation), and every difference is taken from the point itself, which keeps float
// precision on scans far from the origin. No buffer access, no swizzles (glm has none).
#ifndef VKSLAM_POINT_NORMALS_GLSL
#define VKSLAM_POINT_NORMALS_GLSL

#include "normals.glsl"
#include "point_kernels_layout.h"

// A neighbour is used when its index lies in [0, n): -1 pads short lists, and an index the
// host did not check (device-built lists) must never be read.
bool NeighbourUsable(int index, int n) { return index >= 0 && index < n; }

struct NeighbourMean {
  float count;
  vec3 sum;  // sum of (q - p) over the usable neighbours q of point p
};

NeighbourMean EmptyMean() {
  NeighbourMean m;
  m.count = 0.0f;
  m.sum = vec3(0.0f);
  return m;
}

// usable: 1 or 0 (NeighbourUsable); q is ignored when 0.
NeighbourMean AddToMean(NeighbourMean m, vec3 p, vec3 q, float usable) {
  vec3 d = usable > 0.0f ? q - p : vec3(0.0f);
  m.count += usable;
  m.sum += d;
  return m;
}

// Mean of (q - p); zero without neighbours.
vec3 MeanOffset(NeighbourMean m) { return m.sum * (1.0f / max(m.count, 1.0f)); }

struct NeighbourScatter {
  vec3 sq;     // sum of (ex ex, ey ey, ez ez), e = (q - p) - mean offset
  vec3 cross;  // sum of (ex ey, ex ez, ey ez)
};

NeighbourScatter EmptyScatter() {
  NeighbourScatter s;
  s.sq = vec3(0.0f);
  s.cross = vec3(0.0f);
  return s;
}

NeighbourScatter AddToScatter(NeighbourScatter s, vec3 p, vec3 mean_offset, vec3 q,
                              float usable) {
  vec3 e = usable > 0.0f ? (q - p) - mean_offset : vec3(0.0f);
  s.sq += e * e;
  s.cross += vec3(e.x * e.y, e.x * e.z, e.y * e.z);
  return s;
}

struct PointNormalResult {
  vec4 normal;       // unit normal toward the viewpoint, curvature in w; 0 where invalid
  vec4 covariance0;  // GICP covariance (xx, xy, xz, yy); 0 where invalid
  vec4 covariance1;  // (yz, zz, 0, 0); 0 where invalid
};

// Neighbourhoods whose second eigenvalue is below this fraction of the trace are collinear (or
// coincident) to float precision: their normal is undefined, so the point is invalid.
float PlanarityFloor() { return 1.0e-5f; }

PointNormalResult PointNormalFromScatter(NeighbourScatter s, float count, vec3 p,
                                         PointNormalsPush push) {
  float inv_n = 1.0f / max(count, 1.0f);
  vec3 sq = s.sq * inv_n;
  vec3 cr = s.cross * inv_n;
  SmallestEigen e = SmallestEigenSymmetric3(sq.x, cr.x, cr.y, sq.y, cr.z, sq.z);
  // lambda1 from the quadratic the two larger eigenvalues solve, in units of the trace:
  // l1 + l2 = trace - l0, l1 l2 = c1 - l0 (l1 + l2), c1 = sum of the principal 2x2 minors.
  float inv_t = e.trace > 0.0f ? 1.0f / e.trace : 0.0f;
  float a00 = sq.x * inv_t, a11 = sq.y * inv_t, a22 = sq.z * inv_t;
  float a01 = cr.x * inv_t, a02 = cr.y * inv_t, a12 = cr.z * inv_t;
  float c1 = (a00 * a11 - a01 * a01) + (a00 * a22 - a02 * a02) + (a11 * a22 - a12 * a12);
  float l0 = e.value * inv_t;
  float rest = 1.0f - l0;
  float product = c1 - l0 * rest;
  float l1 = 0.5f * (rest - sqrt(max(rest * rest - 4.0f * product, 0.0f)));
  float ok = min(Flag(count >= float(push.size.z)), Flag(l1 > PlanarityFloor()));
  vec3 viewpoint = vec3(push.viewpoint_epsilon.x, push.viewpoint_epsilon.y,
                        push.viewpoint_epsilon.z);
  vec3 n = dot(e.vector, viewpoint - p) < 0.0f ? -e.vector : e.vector;
  float curvature = min(l0, 1.0f / 3.0f);
  // Eigenvalues (epsilon, 1, 1) in the eigenvector basis: C = I - (1 - epsilon) n n^T.
  float a = 1.0f - push.viewpoint_epsilon.w;
  PointNormalResult r;
  r.normal = ok > 0.0f ? vec4(n, curvature) : vec4(0.0f);
  r.covariance0 = ok > 0.0f ? vec4(1.0f - a * n.x * n.x, -a * n.x * n.y, -a * n.x * n.z,
                                   1.0f - a * n.y * n.y)
                            : vec4(0.0f);
  r.covariance1 = ok > 0.0f ? vec4(-a * n.y * n.z, 1.0f - a * n.z * n.z, 0.0f, 0.0f)
                            : vec4(0.0f);
  return r;
}

#endif
