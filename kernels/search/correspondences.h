// Correspondence search and k-nearest-neighbour queries on a PointGrid (kernels/search/spatial_grid.h).
//
// FindCorrespondences: for each source point p_s (source frame), q = T_target_source p_s (target
// frame) and, among the target points t with |t - q|^2 <= max_distance_m^2 (float32), the one
// the mode prefers:
//   kNearest         smallest |t - q|^2.
//   kNormalShooting  smallest squared distance of t from the line through q along the rotated
//                    source normal R n_s (needs source normals; a zero source normal gets no
//                    correspondence); distance2 still reports |t - q|^2 of the chosen pair.
//   kCompatible      smallest |t - q|^2 among the targets whose normal makes at most
//                    max_normal_angle_deg with R n_s (checked when both clouds have normals; a
//                    zero normal on either side is then incompatible) and whose intensity
//                    differs by at most max_intensity_difference (when both have intensities,
//                    or colours, compared as luminance: MatchingIntensities; infinity disables
//                    the check).
// Ties go to the smaller key, then the smaller target index, so results never depend on memory
// order. The search is exact: of the cells the box q +- max_distance_m touches it visits the
// query's own cell first, then every other cell unless a lower bound of its distance from q
// (CellLowerBound2 in spatial_grid.glsl, loosened for float rounding) exceeds the best distance
// found so far (kNearest, kCompatible) or the radius (kNormalShooting). A cell about half the
// radius visits far fewer points than a cell of the radius on dense clouds. (On the CPU,
// kNearest runs on a tree of boxes over the grid's points instead, kernels/search/point_tree_backends.h: the
// same answers.)
//
// Results (Correspondences): one entry per source point; target_index -1 and distance2 0 where
// no target qualifies, the source point is not finite, or q lies beyond 2^25 cells.
//
// Parity: both backends run the same per-candidate math (shaders/common/spatial_grid.glsl);
// the transform may round differently in GLSL and C++ (kCorrespondenceParityRelEps), so an
// index may differ only where two candidates' keys (or a key and the radius) are within that
// relative epsilon; distance2 then agrees to the same relative epsilon.
//
// Errors (vkslam::Error, kInvalidArgument): a source failing CheckPointCloud(source,
// "source cloud", {min_points = 0, finite_points = false}) (an empty source gives empty
// results), kNormalShooting without source normals, max_distance_m not in (0, 4 x cell size],
// max_normal_angle_deg not in [0, 180], a negative or NaN max_intensity_difference, a context
// whose backend is not the grid's. kUnsupported when the source exceeds device buffer limits.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <vector>

#include "vkslam/engine/context.h"
#include "vkslam/engine/enum_names.h"
#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {

class PointGrid;

enum class CorrespondenceMode { kNearest, kNormalShooting, kCompatible };
template <>
struct EnumNames<CorrespondenceMode> {
  static constexpr const char* kWhat = "correspondence mode";
  static constexpr NamedValue<CorrespondenceMode> kTable[] = {
      {CorrespondenceMode::kNearest, "nearest"},
      {CorrespondenceMode::kNormalShooting, "normal-shooting"},
      {CorrespondenceMode::kCompatible, "compatible"}};
};

struct CorrespondenceOptions {
  CorrespondenceMode mode = CorrespondenceMode::kNearest;
  // Search radius, metres: in (0, 4 x grid cell size]; the search is exact within it.
  float max_distance_m = 0.05f;
  // kCompatible only: largest angle between target normal and rotated source normal, degrees,
  // in [0, 180]; largest |intensity difference| (>= 0; infinity disables).
  float max_normal_angle_deg = 30.f;
  float max_intensity_difference = INFINITY;

  // Empty when every field is in range, else the first broken rule naming the field. The
  // radius's bound by the grid's cell size is checked where the grid is known.
  std::string Validate() const;
};

struct Correspondences {
  std::vector<int32_t> target_index;  // per source point; -1: none
  std::vector<float> distance2;       // |t - q|^2 (m^2) of the pair; 0 where none
};

// Relative epsilon of the CPU / Vulkan parity of the searches (see above).
constexpr double kCorrespondenceParityRelEps = 1e-5;

Correspondences FindCorrespondences(Context& context, const PointGrid& target,
                                    const PointCloud& source,
                                    const Eigen::Matrix4f& T_target_source,
                                    const CorrespondenceOptions& options = {});

// k nearest neighbours: for each query (target frame), up to k target points with
// |t - q|^2 <= radius_m^2, sorted by distance2 then target index; entries past the found ones
// are -1 / 0. Query m's results are indices[m * k .. m * k + k - 1] (and distance2 alike). A
// query that is one of the grid's points finds itself (distance2 0). Non-finite queries find
// nothing. Exact within radius_m (the search visits every cell of the box q +- radius_m).
// Parity as FindCorrespondences (the distances are computed identically; the sets differ only
// where a distance ties the radius within kCorrespondenceParityRelEps).
// Errors (kInvalidArgument): k not in [1, 64], radius_m not in (0, 4 x cell size], a context
// of another backend; kUnsupported when queries x k exceed device buffer limits.
struct KNearest {
  int k = 0;
  std::vector<int32_t> indices;
  std::vector<float> distance2;
};
KNearest FindKNearest(Context& context, const PointGrid& grid,
                      const std::vector<Eigen::Vector3f>& queries, int k, float radius_m);

}  // namespace vkslam
