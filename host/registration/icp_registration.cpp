// Register(): the ICP loop (icp_loop.h) with the device search's pairs (voxel grid, k-NN
// normals, correspondence search and reduction in kernels/), and the shared option checks.
#include "vkslam/host/registration/icp_registration.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/host/registration/icp_loop.h"
#include "vkslam/host/registration/icp_registration_internal.h"
#include "vkslam/kernels/core/rigid_transform.h"
#include "vkslam/kernels/points/point_normals.h"
#include "vkslam/kernels/points/voxel_downsample.h"
#include "vkslam/kernels/search/spatial_grid.h"

namespace vkslam {

std::string RegistrationScale::Validate() const {
  return FieldCheck("RegistrationScale")
      .NonNegative("voxel_size_m", voxel_size_m)
      .Positive("max_distance_m", max_distance_m)
      .Rule(max_iterations >= 1, "max_iterations", std::to_string(max_iterations), "must be >= 1")
      .problem();
}

std::string RegistrationOptions::Validate() const {
  FieldCheck check("RegistrationOptions");
  check.NamedValue("method", method, "RegistrationMethod");
  if (check.problem().empty() && scales.empty()) {
    return "RegistrationOptions::scales is empty (it needs at least one scale)";
  }
  for (size_t i = 0; i < scales.size(); ++i) {
    const std::string problem = scales[i].Validate();
    if (!problem.empty()) check.Nested(("scales[" + std::to_string(i) + "]").c_str(), problem);
  }
  // The fields IcpScaleTermOptions passes to the ICP term, in IcpTermOptions' ranges; a
  // loss_scale <= 0 (or NaN) means the scale's default.
  return check.OneOf("loss", loss, kIcpLosses, "ICP implements")
      .Rule(!(loss_scale > 0.f) || std::isfinite(loss_scale), "loss_scale", loss_scale,
            "must be finite (<= 0: the scale's default)")
      .NamedValue("correspondence", correspondence, "CorrespondenceMode")
      .InHalfOpenBelow("trim_fraction", trim_fraction, 0.0, 1.0)
      .Rule(std::isfinite(median_factor) && median_factor >= 0.f, "median_factor", median_factor,
            "must be 0 (off) or > 0")
      .InHalfOpenAbove("max_normal_angle_deg", max_normal_angle_deg, 0.0, 180.0)
      .Rule(max_intensity_difference >= 0.f, "max_intensity_difference", max_intensity_difference,
            "must be >= 0 (infinity disables the check)")
      .InRange("normal_neighbours", normal_neighbours, 3, 64)
      .Rule(std::isfinite(normal_radius_m), "normal_radius_m", normal_radius_m,
            "must be finite (<= 0: the scale's default)")
      .InHalfOpenAbove("gicp_epsilon", gicp_epsilon, 0.0, 1.0)
      .Rule(relative_fitness >= 0.0, "relative_fitness", relative_fitness, "must be >= 0")
      .Rule(relative_rmse >= 0.0, "relative_rmse", relative_rmse, "must be >= 0")
      .Rule(min_update_translation_m >= 0.0, "min_update_translation_m", min_update_translation_m,
            "must be >= 0")
      .Rule(min_update_rotation_deg >= 0.0, "min_update_rotation_deg", min_update_rotation_deg,
            "must be >= 0")
      .Rule(ceres_iterations >= 1, "ceres_iterations", std::to_string(ceres_iterations),
            "must be >= 1")
      .NamedValue("device_nearest", device_nearest, "DeviceNearestStructure")
      .problem();
}

namespace internal {

void CheckRegistrationOptions(const RegistrationOptions& o) { ThrowIfInvalid(o.Validate()); }

void CheckRigidPose(const Eigen::Isometry3d& T) {
  CheckRigidTransform(T.matrix(), "T_initial");
}

// Grid cells per search radius. Smaller cells test fewer candidates but cost more hash probes;
// measured on the TUM pair at 1 cm (35k points, radius 5 cm, 1 thread): 0.5 / 1 / 2 / 4 cells
// per radius took 23.6 / 20.5 / 43.4 / 173 ms per search (the box walk), and 0.7 / 1 / 1.5 / 2
// cost 1.10 / 1.00 / 1.02 / 1.13 of the instructions of a whole registration with the CPU ring
// search. A cell a hair over the radius keeps every point within the radius in the first ring.
constexpr float kSearchCellsPerRadius = 0.99f;

// A target grid for the correspondence and k-NN searches within radius_m. Its cell is the
// radius, unless such a cell would hold more than kDenseCellPoints points on average (a dense
// scan with a wide radius: the bunny at 2 cm holds ~360): then the cell shrinks as a surface's
// point count does, with its area, to about kCellPoints per cell, and at most to radius / 4 (the
// searches accept a radius of up to 4 cells). Both backends' searches visit the query's own cell
// first and skip cells by their distance bounds, so a finer grid costs mostly bound tests; the
// answers are the same with any cell. Measured on the bunny pair (CPU, 1 thread, the bench's
// start): 64 points per cell 173 ms, 12 per cell 456 ms, the radius (363 per cell) 258 ms; in
// instructions with the cells' bounding boxes, 16 / 32 / 64 / 128 / 256 points per cell cost
// 1.28 / 1.16 / 1 / 1.20 / 1.67; on lavapipe, GICP on the bunny test (its k-NN covariances)
// went from 705 to 550 ms. On the TUM pair at 1 cm (15 per cell) the radius was best. (The CPU
// nearest and k-NN searches descend a tree instead and never build the cells: on the CPU only
// the other correspondence modes take this grid.)
constexpr double kDenseCellPoints = 64.0;
constexpr double kCellPoints = 64.0;
std::shared_ptr<const PointGrid> SearchGrid(Context& context, const PointCloud& target,
                                            float radius_m) {
  auto grid = std::make_shared<PointGrid>(context, target,
                                          PointGridOptions{radius_m / kSearchCellsPerRadius});
  const double per_cell =
      double(grid->size()) / double(std::max<size_t>(1, grid->occupied_cells()));
  if (per_cell <= kDenseCellPoints) return grid;
  const float cell = std::max(radius_m / 3.99f, grid->cell_size_m() *
                                                  float(std::sqrt(kCellPoints / per_cell)));
  return std::make_shared<PointGrid>(context, target, PointGridOptions{cell});
}

// The k-NN neighbourhoods of a cloud's own points within radius_m.
NeighbourLists Neighbours(Context& context, const PointCloud& cloud, int k, float radius_m) {
  // The CPU k-NN search descends its own tree (kernels/search/point_tree_backends.h), not the grid's cells.
  const std::shared_ptr<const PointGrid> grid =
      context.backend() == Backend::kCpu
          ? std::make_shared<PointGrid>(context, cloud, PointGridOptions{radius_m})
          : SearchGrid(context, cloud, radius_m);
  KNearest knn = FindKNearest(context, *grid, cloud.points, k, radius_m);
  NeighbourLists lists;
  lists.k = knn.k;
  lists.indices = std::move(knn.indices);
  return lists;
}

}  // namespace internal

using internal::IcpHostPairs;
using internal::Neighbours;
using internal::SearchGrid;

namespace {

// One scale's clouds with what the method needs.
struct ScaleData {
  PointCloud source;
  PointCloud target;
  std::vector<PackedCovariance> source_covariances;
  std::vector<PackedCovariance> target_covariances;
};

ScaleData PrepareScale(Context& context, const PointCloud& source, const PointCloud& target,
                       const RegistrationScale& scale, const RegistrationOptions& o) {
  ScaleData d;
  d.source = scale.voxel_size_m > 0.f ? VoxelDownsample(context, source, scale.voxel_size_m)
                                      : source;
  d.target = scale.voxel_size_m > 0.f ? VoxelDownsample(context, target, scale.voxel_size_m)
                                      : target;
  const bool normal_test = o.max_normal_angle_deg < 180.f;
  const bool target_normals = o.method == RegistrationMethod::kPointToPlane ||
                              o.method == RegistrationMethod::kAffine || normal_test;
  const bool source_normals = normal_test || o.correspondence != CorrespondenceMode::kNearest;
  const bool gicp = o.method == RegistrationMethod::kGicp;
  const float radius = o.normal_radius_m > 0.f     ? o.normal_radius_m
                       : scale.voxel_size_m > 0.f ? 2.f * scale.voxel_size_m
                                                  : scale.max_distance_m;
  auto attach = [&](PointCloud& cloud, bool normals, std::vector<PackedCovariance>* cov) {
    if (!normals && !gicp) return;
    const bool need_normals = normals && !cloud.has_normals();
    if (!need_normals && !gicp) return;
    const NeighbourLists lists = Neighbours(context, cloud, o.normal_neighbours, radius);
    if (need_normals) {
      cloud.normals = EstimatePointNormals(context, cloud.points, lists).normals;
    }
    if (gicp) *cov = EstimateGicpCovariances(context, cloud.points, lists, o.gicp_epsilon).upper;
  };
  attach(d.source, source_normals, &d.source_covariances);
  attach(d.target, target_normals, &d.target_covariances);
  return d;
}

// The pairs of the device correspondence search (kernels/icp: search, rejection, reduction).
class SearchPairs final : public internal::IcpPairProvider {
 public:
  SearchPairs(IcpTerm term, const IcpTermOptions& options)
      : term_(std::move(term)), options_(options) {}
  IcpEvaluation Evaluate(const Eigen::Isometry3d& T) override {
    return term_.Evaluate(T, options_);
  }
  NormalEquations EvaluateFixed(const Eigen::Isometry3d& T) override {
    return term_.EvaluateWithLastPairs(T).equations;
  }
  IcpHostPairs HostPairs(const Eigen::Isometry3d& T) override {
    const Correspondences c = term_.LastCorrespondences();
    const PointCloud& source = term_.source();
    const PointCloud& target = term_.target().target();
    IcpHostPairs pairs;
    for (size_t i = 0; i < c.target_index.size(); ++i) {
      const int32_t j = c.target_index[i];
      if (j < 0) continue;
      pairs.a.push_back(T * source.points[i].cast<double>());
      pairs.b.push_back(target.points[size_t(j)].cast<double>());
      if (target.has_normals()) pairs.normals.push_back(target.normals[size_t(j)].cast<double>());
    }
    return pairs;
  }

 private:
  IcpTerm term_;
  IcpTermOptions options_;
};

}  // namespace

namespace {

// Median distance from 256 evenly strided points to their nearest other (distinct) point.
double MedianSpacing(const PointCloud& cloud) {
  constexpr size_t kSamples = 256;
  const size_t n = cloud.size();
  const size_t step = std::max<size_t>(1, n / kSamples);
  std::vector<float> nearest;
  for (size_t i = 0; i < n; i += step) {
    const Eigen::Vector3f q = cloud.points[i];
    float best = std::numeric_limits<float>::infinity();
    for (const Eigen::Vector3f& p : cloud.points) {
      const float d2 = (p - q).squaredNorm();
      if (d2 > 0.f && d2 < best) best = d2;
    }
    if (std::isfinite(best)) nearest.push_back(best);
  }
  if (nearest.empty()) return 0.0;
  auto mid = nearest.begin() + nearest.size() / 2;
  std::nth_element(nearest.begin(), mid, nearest.end());
  return std::sqrt(double(*mid));
}

double BoxDiagonal(const PointCloud& cloud) {
  Eigen::Vector3f lo = cloud.points.front(), hi = lo;
  for (const Eigen::Vector3f& p : cloud.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return double((hi - lo).norm());
}

}  // namespace

SuggestedScales SuggestRegistrationScales(const PointCloud& source, const PointCloud& target) {
  PointCloudRequirements req;
  req.min_points = 3;
  CheckPointCloud(source, "source cloud", req);
  CheckPointCloud(target, "target cloud", req);
  SuggestedScales out;
  out.spacing_m = std::max(MedianSpacing(source), MedianSpacing(target));
  out.extent_m = std::max(BoxDiagonal(source), BoxDiagonal(target));
  const double v = std::max(4.0 * out.spacing_m, out.extent_m / 400.0);
  RegistrationScale coarse, fine;
  coarse.voxel_size_m = float(2.0 * v);
  coarse.max_distance_m = float(12.0 * v);
  fine.voxel_size_m = float(v);
  fine.max_distance_m = float(3.0 * v);
  if (!(v > 0.0)) {  // every point at one place: nothing to adapt to
    coarse = fine = RegistrationScale{};
  }
  out.scales = {coarse, fine};
  return out;
}

RegistrationResult Register(Context& context, const PointCloud& source, const PointCloud& target,
                            const Eigen::Isometry3d& T_initial, const RegistrationOptions& o) {
  internal::CheckRegistrationOptions(o);
  PointCloudRequirements req;
  req.min_points = 3;
  CheckPointCloud(source, "source cloud", req);
  CheckPointCloud(target, "target cloud", req);
  internal::CheckRigidPose(T_initial);

  const auto setup = [&](const RegistrationScale& scale, RegistrationScaleReport* report,
                         std::string* skip) -> std::unique_ptr<internal::IcpPairProvider> {
    ScaleData data = PrepareScale(context, source, target, scale, o);
    report->source_points = data.source.size();
    report->target_points = data.target.size();
    if (data.source.size() < 3 || data.target.size() < 3) {
      *skip = "fewer than 3 points after downsampling";
      return nullptr;
    }
    // A nearest search that walks the tree (kernels/search/point_tree_backends.h) never builds the grid's
    // cells, so their size does not matter there.
    std::shared_ptr<const PointGrid> grid =
        o.correspondence == CorrespondenceMode::kNearest &&
                NearestSearchWalksTree(context, o.device_nearest)
            ? std::make_shared<PointGrid>(context, data.target,
                                          PointGridOptions{scale.max_distance_m})
            : SearchGrid(context, data.target, scale.max_distance_m);
    IcpTerm term(context, data.source, grid, std::move(data.source_covariances),
                 std::move(data.target_covariances));
    return std::make_unique<SearchPairs>(std::move(term),
                                         internal::IcpScaleTermOptions(o, scale));
  };
  return internal::RunIcp(o, T_initial, setup);
}

}  // namespace vkslam
