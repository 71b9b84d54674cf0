// Per-pixel math of plane extraction (kernels/image/planes.h), shared by the planes_*.comp shaders and
// the CPU twin (kernels/image/planes_cpu.cpp). No buffer access here: the callers loop over modes,
// peaks and neighbours and pass one candidate at a time.
#ifndef VKSLAM_PLANES_GLSL
#define VKSLAM_PLANES_GLSL

#include "planes_layout.h"

// The grid's frame: its poles lie along (1, 1, 1) / sqrt(3) in the camera frame, a direction
// few camera-facing surfaces have (floors, walls and table tops face along +-x, -y or -z), so
// no common plane's votes fall into the thin cells around a pole.
vec3 SpherePole() { return vec3(0.57735027f, 0.57735027f, 0.57735027f); }
vec3 SphereAxisA() { return vec3(0.70710678f, -0.70710678f, 0.0f); }
vec3 SphereAxisB() { return vec3(0.40824829f, 0.40824829f, -0.81649658f); }

// Bin of unit vector n in the Lambert cylindrical equal-area grid: rows uniform in
// t = n . pole in [-1, 1], columns uniform in the azimuth around the pole. Every bin covers
// 4 pi / (rows cols) steradians (Archimedes' hat-box theorem).
int SphereBin(vec3 n, int rows, int cols) {
  float t = dot(n, SpherePole());
  float azimuth = atan(dot(n, SphereAxisB()), dot(n, SphereAxisA()));  // (-pi, pi]
  int row = clamp(int((t + 1.0f) * 0.5f * float(rows)), 0, rows - 1);
  int col = clamp(int((azimuth + 3.14159265f) * (0.15915494f * float(cols))), 0, cols - 1);
  return row * cols + col;
}

// Signed plane offset d of point p on the plane through p with unit normal n: n . x + d = 0.
float PlaneOffset(vec3 n, vec3 p) { return -dot(n, p); }

// Offset histogram bin of offset d (clamped into the histogram's range). Clamped as a float
// before the conversion: int() of a value beyond the int range is undefined in C++ and GLSL.
int OffsetBin(float d, float lowest_m, float bin_m, int bins) {
  return int(clamp(floor((d - lowest_m) / bin_m), 0.0f, float(bins - 1)));
}

// Depth in whole centimetres for the offset histogram's depth sums (integers add exactly on
// both backends, in any order).
uint DepthCentimetres(float z) { return uint(clamp(z * 100.0f + 0.5f, 0.0f, 6553.0f)); }

// Distance tolerance at depth z for a structured-light sensor: k sigma(z) with
// sigma(z) = a + b (z - c)^2, plus half the sensor's depth-quantisation step step_per_z2 z^2
// (kernels/image/planes.h, DepthTolerance), never below min_m.
float DepthToleranceM(float z, vec4 model, float min_m, float step_per_z2) {
  float dz = z - model.z;
  return max(model.w * (model.x + model.y * dz * dz) + 0.5f * step_per_z2 * z * z, min_m);
}

// Score of a candidate for a pixel: larger is better, negative means "not acceptable".
// Normal mode: the cosine between the pixel's normal and the mode, if at least cos_max.
float ModeScore(vec3 n, vec3 mode, float cos_max) {
  float c = dot(n, mode);
  return c >= cos_max ? c : -1.0f;
}

// Offset peak (or fitted plane): 1 - |distance| / tolerance, if the distance is within the
// tolerance (so the nearest plane wins, measured in the pixel's own noise units).
float DistanceScore(float distance_m, float tolerance_m) {
  float a = abs(distance_m);
  return a <= tolerance_m ? 1.0f - a / tolerance_m : -1.0f;
}

// Signed distance of point p from plane (n, d): n . p + d.
float PlaneDistance(vec4 plane, vec3 p) { return dot(vec3(plane.x, plane.y, plane.z), p) + plane.w; }

// Whether a pixel's normal n allows plane (n, d): within the angle, or the pixel has no normal
// (has_normal = 0: depth edges, sparse windows), where distance alone decides.
bool PlaneFacing(vec3 n, float has_normal, vec4 plane, float cos_max) {
  return has_normal == 0.0f || dot(n, vec3(plane.x, plane.y, plane.z)) >= cos_max;
}

// Fitted plane (n, d) for reassignment: distance within the depth tolerance and the normal
// allowed by PlaneFacing; the score is the distance score.
float PlaneScore(vec3 n, float has_normal, vec3 p, vec4 plane, float tolerance_m,
                 float cos_max) {
  return PlaneFacing(n, has_normal, plane, cos_max)
             ? DistanceScore(PlaneDistance(plane, p), tolerance_m)
             : -1.0f;
}

// Whether PlaneScore(...) >= 0, without its division: for a pixel with a single candidate
// only acceptance matters.
bool PlaneAccepts(vec3 n, float has_normal, vec3 p, vec4 plane, float tolerance_m,
                  float cos_max) {
  return PlaneFacing(n, has_normal, plane, cos_max) &&
         abs(PlaneDistance(plane, p)) <= tolerance_m;
}

// The normal a full-resolution pixel is checked with against candidate planes when it is
// labelled from the clustering level, as (normal, cos of the largest angle allowed):
// - the coarse cell's normal within the reassignment angle, where the pixel's own normal agrees
//   with it (cos_agree): smooth, with a 2^level times wider support;
// - where they disagree and the coarse cell is curved (its curvature, the normal's w, at least
//   edge_min_curvature: it straddles an edge or a thin face, so its normal mixes two surfaces),
//   the pixel's own normal within the looser edge angle: it still tells a box side from its top;
// - no check (cos -2) elsewhere: a flat cell with a disagreeing pixel normal is noise (far
//   pixels), and a missing normal gives nothing to check; distance alone decides.
// Written as per-component selects, without early returns, so the CPU twin's pixel loop
// vectorizes.
vec4 RefineNormalCheck(vec3 n_full, float valid_full, vec4 coarse, float valid_coarse,
                       float cos_agree, float cos_max, float cos_edge, float edge_min_curvature) {
  vec3 n_coarse = vec3(coarse.x, coarse.y, coarse.z);
  bool no_normal = valid_full == 0.0f || valid_coarse == 0.0f;
  bool agree = dot(n_full, n_coarse) >= cos_agree;
  bool own = !no_normal && !agree;
  float own_cos = coarse.w >= edge_min_curvature ? cos_edge : -2.0f;
  float cos_check = no_normal ? -2.0f : (agree ? cos_max : own_cos);
  return vec4(own ? n_full.x : n_coarse.x, own ? n_full.y : n_coarse.y,
              own ? n_full.z : n_coarse.z, cos_check);
}

// Segment moments (AccumulateSegmentMoments) are summed per image row and label in float, about
// p0, the first point of that label in the row: q = p - p0 stays within the row's extent, so
// float keeps the spread of a plane's points (summed about the camera, the small normal-
// direction spread would drown in the rounding of p p^T). A row slot is 4 vec4:
//   s0 = (p0, count), s1 = (sum q, sum qz^3), s2 = (sum qx qx, qx qy, qx qz, qy qy),
//   s3 = (sum qy qz, qz qz, first u, last u).
// A pixel at column u adds count += 1 and, with q = p - p0, the three updates below. The host
// moves each slot's sums to the origin and adds the rows in double.
vec4 MomentSlotLinear(vec4 s1, vec3 q) { return s1 + vec4(q.x, q.y, q.z, q.z * q.z * q.z); }
vec4 MomentSlotOuter(vec4 s2, vec3 q) {
  return s2 + vec4(q.x, q.x, q.x, q.y) * vec4(q.x, q.y, q.z, q.y);
}
vec4 MomentSlotRest(vec4 s3, vec3 q, float u) {
  return vec4(s3.x + q.y * q.z, s3.y + q.z * q.z, s3.z, u);
}

#endif
