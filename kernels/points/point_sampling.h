// Point subsets for registration (Rusinkiewicz & Levoy, "Efficient Variants of the ICP
// Algorithm", 2001, sec. 3): uniform, random, normal-space and feature-based (curvature, LOAM
// edge / planar points).
//
// Every selection is a std::vector<int32_t> of point indices in increasing order, without
// duplicates, identical on both backends and from run to run (no order-dependent atomics:
// per-point decisions are written as bit masks, per-cell counts use integer atomics, whose
// totals do not depend on their order). An empty input gives an empty selection.
//
// The random choices use one stateless integer hash, written once in
// shaders/common/point_sampling.glsl: PointHash(seed, i) = PcgHash(i ^ PcgHash(seed)), with
// PcgHash the PCG hash of Jarzynski & Olano ("Hash Functions for GPU Rendering", JCGT 2020).
// A point is kept when its hash is at most a limit L: probability (L + 1) / 2^32.
//
// Errors (vkslam::Error, kInvalidArgument, naming the offending option / index): see each
// function. Buffers beyond the device's maxStorageBufferRange (128 MiB on lavapipe) are refused
// with kUnsupported. Nothing the caller passed is modified.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "vkslam/engine/context.h"
#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {

// Every stride-th point: 0, stride, 2 stride, ... (host only: nothing to compute).
// stride >= 1.
std::vector<int32_t> SampleUniform(size_t point_count, int stride);

// Point i is kept when PointHash(seed, i) <= L, L = ceil(fraction 2^32) - 1: each point
// independently with probability fraction (to within 2^-32), about fraction * point_count in
// all (binomial), the same points on both backends for the same seed. fraction in (0, 1]
// (1 keeps every point).
std::vector<int32_t> SampleRandom(Context& context, size_t point_count, float fraction,
                                  uint32_t seed);

// Normal-space sampling (Rusinkiewicz & Levoy sec. 3.1): spreads the selection as equally as
// possible over the directions of the normals, so that the few points that constrain a motion
// (walls of a corridor, the sides of a groove) are not drowned by a dominant plane.
//   Cells: a cube map of the unit sphere, 6 faces x side x side cells (shaders/common/
//     point_sampling.glsl, NormalCubeCell): the face is the normal's largest |component| with its
//     sign, the cell the grid position of the other two components divided by it. An odd side
//     (default 5: 150 cells, about 18 degrees across at a face centre) puts the axis directions
//     (floors, walls) in the middle of a cell rather than on a cell corner.
//   Quotas (water-filling over the occupied cells, exact integers): the largest q with
//     sum_c min(count_c, q) <= target_count, then one more for the lowest-numbered cells with
//     count_c > q until the quotas sum to target_count; quota_c = min(count_c, that). Every
//     point is kept when target_count >= the number of points with a normal.
//   Choice within a cell: point i of cell c is kept when PointHash(seed, i) <= L_c,
//     L_c = ceil(quota_c / count_c 2^32) - 1 (none when quota_c = 0): each cell keeps about
//     quota_c points (binomial around it, exactly count_c when quota_c = count_c), so about
//     target_count in all.
// Points whose normal is (0, 0, 0) ("no normal", e.g. invalid in EstimatePointNormals) are never
// selected. Normals need not be unit length. The Vulkan path makes two submits (cell counts
// back to the host, quotas, keep mask).
// Errors: a non-finite normal (its index is named), side outside [1, 16].
struct NormalSpaceOptions {
  size_t target_count = 1000;
  int cells_per_face_side = 5;
  uint32_t seed = 0;

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};
std::vector<int32_t> SampleNormalSpace(Context& context,
                                       const std::vector<Eigen::Vector3f>& normals,
                                       const NormalSpaceOptions& options = {});

// Feature-based sampling on PCA curvature (PointNormals::curvature, surface variation in
// [0, 1/3]): the points with curvature >= min_curvature. Errors: a non-finite curvature (its
// index is named), a non-finite min_curvature.
std::vector<int32_t> SampleByCurvature(Context& context, const std::vector<float>& curvature,
                                       float min_curvature);
// The `count` points of highest curvature, ties broken by the lower index (host only: one
// selection pass; all points when count >= size). Errors: a non-finite curvature.
std::vector<int32_t> SampleHighestCurvature(const std::vector<float>& curvature, size_t count);

// LOAM feature points of an organized ring scan (Zhang & Singh, "LOAM: Lidar Odometry and
// Mapping in Real-time", RSS 2014, sec. V-A). The cloud is rings x width (PointCloud height x
// width; an unorganized cloud is one ring), each row one laser ring in firing order; NaN points
// are missing returns. Per point (both backends, shaders/common/point_sampling.glsl):
//   c_i = |sum over the m ring neighbours on each side of (p_j - p_i)| / (2 m |p_i|),
// -1 (undefined) where one of those 2 m neighbours is missing or off the ring (the first and
// last m columns: a ring is not treated as closed), or p_i is missing or at the origin.
// Selection (host, the same code for both backends): each ring is cut into `segments` equal
// column ranges; in each, edge points are taken in decreasing c (ties: lower index) while
// c > edge_threshold, up to max_edges_per_segment, then planar points in increasing c while
// c < planar_threshold, up to max_planar_per_segment. A point taken either way makes the
// m points on each side of it on its ring ineligible (LOAM's spacing rule). Not implemented:
// LOAM's rejection of occluded points and of surfaces parallel to the beam.
// Errors: cloud layout (CheckPointCloud; NaN points allowed), half_window < 1, segments < 1,
// negative maxima, non-finite thresholds.
struct LoamOptions {
  int half_window = 5;  // m: LOAM uses 5 points on each side
  int segments = 6;     // per ring, as LOAM
  int max_edges_per_segment = 2;
  int max_planar_per_segment = 4;
  // On c (dimensionless). For a scan with azimuth step d (radians) a 90-degree corner gives
  // c ~ 3 d at the corner column (0.026 at 0.5 degrees), a flat wall c < 0.002 unless seen at
  // grazing incidence, most of it below 1e-3 (measured on tests' RoomScan).
  float edge_threshold = 0.01f;
  float planar_threshold = 0.001f;

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};
struct LoamFeatures {
  std::vector<float> smoothness;  // c per point, -1 where undefined
  std::vector<int32_t> edges;     // increasing indices
  std::vector<int32_t> planar;    // increasing indices
};
// Parity: smoothness values agree within kLoamSmoothnessParityRel (relative); on lavapipe they
// are bit-identical, so the selections are too.
constexpr double kLoamSmoothnessParityRel = 1e-5;
LoamFeatures SelectLoamFeatures(Context& context, const PointCloud& ring_scan,
                                const LoamOptions& options = {});

}  // namespace vkslam
