// One ICP evaluation on the device: correspondence search, rejection, the per-pair residual
// terms with robust IRLS weights, and their reduction to 6-DoF normal equations, all in one
// submit (two when a rejection needs the distance distribution on the host).
//
// Metrics (residual of a source point p, transformed to q = T p, paired with target point s):
//   kPointToPoint  q - s (3 rows);
//   kPointToPlane  n_s . (q - s) (Chen & Medioni 1992; target normals required);
//   kGicp          W (q - s), W^T W = (C_s + R C_p R^T)^-1 (Segal et al. 2009, eq. 2; source
//                  and target covariances required, e.g. EstimateGicpCovariances).
// The Jacobians are those of the left perturbation T <- exp(delta) T, delta = (v, w)
// (kernels/core/normal_equations.h), so a Ceres solve on the SE(3) manifold can take them as is.
//
// Rejection (Rusinkiewicz & Levoy 2001, sec. 5), applied in this order:
//   - distance: pairs farther than search.max_distance_m are never made (exact search);
//   - trim_fraction: the given fraction of found pairs with the largest distances is dropped
//     (trimmed ICP, Chetverikov et al. 2002);
//   - median_factor: pairs with distance > median_factor * median(distance) are dropped
//     (adaptive, after Masuda; e.g. 3);
//   - max_normal_angle_deg: pairs whose rotated source normal and target normal differ by
//     more are dropped (needs both normal sets).
// Trimming and the median need the distances on the host: they cost a second submit.
//
// Robust losses on the pair's residual norm e (metres; GICP: Mahalanobis units) with scale k:
// Huber, Cauchy, Tukey; IRLS weights rho'(e) / e, cost 2 rho(e) (shaders/common/icp.glsl).
// The cost is truncated: a source point without an accepted pair adds unpaired_cost (default
// max_distance^2, the most a paired point can cost under L2), so that losing pairs never
// makes a pose look better than keeping them.
//
// Parity: CPU and Vulkan run the same per-pair math (shaders/common/icp.glsl); their normal
// equations agree within kIcpParityRelative (relative Frobenius norm of H and g; cost), given
// equal correspondences (kernels/search/correspondences.h says when those can differ: near-ties).
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "vkslam/engine/context.h"
#include "vkslam/kernels/core/normal_equations.h"
#include "vkslam/kernels/core/point_cloud.h"
#include "vkslam/kernels/core/robust_loss.h"
#include "vkslam/kernels/search/correspondences.h"
#include "vkslam/kernels/search/spatial_grid.h"

namespace vkslam {

enum class IcpMetric { kPointToPoint, kPointToPlane, kGicp };
template <>
struct EnumNames<IcpMetric> {
  static constexpr const char* kWhat = "ICP metric";
  static constexpr NamedValue<IcpMetric> kTable[] = {{IcpMetric::kPointToPoint, "point-to-point"},
                                                     {IcpMetric::kPointToPlane, "point-to-plane"},
                                                     {IcpMetric::kGicp, "gicp"}};
};

// The robust losses the ICP terms implement (kernels/core/robust_loss.h).
constexpr RobustLoss kIcpLosses[] = {RobustLoss::kL2, RobustLoss::kHuber, RobustLoss::kCauchy,
                                     RobustLoss::kTukey};

// A symmetric 3x3 covariance as its upper triangle (xx, xy, xz, yy, yz, zz).
using PackedCovariance = Eigen::Matrix<float, 6, 1>;

constexpr double kIcpParityRelative = 1e-4;

// The IRLS weight rho'(e) / e of `loss` at scale k for a pair with squared residual norm e2
// (the shaders' function, for host-side solvers such as the closed-form point-to-point fit).
float IcpLossWeight(RobustLoss loss, float k, float e2);
// Its cost 2 rho(e) (L2: e2), the term NormalEquations::cost sums.
float IcpLossCost(RobustLoss loss, float k, float e2);

// Rejected with Error (kInvalidArgument) naming the field when outside the ranges given.
struct IcpTermOptions {
  IcpMetric metric = IcpMetric::kPointToPlane;
  RobustLoss loss = RobustLoss::kL2;  // one of kIcpLosses
  float loss_scale = 0.05f;  // > 0, residual units (metres; GICP: Mahalanobis, e.g. 2)
  CorrespondenceOptions search;       // mode and max_distance_m (<= 4 x the grid's cell size)
  float trim_fraction = 0.f;          // [0, 1)
  float median_factor = 0.f;          // 0 (off) or > 0
  float max_normal_angle_deg = 180.f; // (0, 180]; 180 turns the test off
  float unpaired_cost = -1.f;         // < 0: max_distance^2; else >= 0 (m^2 / loss units)
  // Vulkan: what the kNearest search walks (kernels/search/spatial_grid.h).
  DeviceNearestStructure device_nearest = DeviceNearestStructure::kAuto;

  // Empty when every field is in range, else the first broken rule naming the field. The
  // search radius's bound by the grid's cell size is checked where the grid is known.
  std::string Validate() const;
};

struct IcpEvaluation {
  NormalEquations equations;  // count = accepted pairs, candidates = source points
  double fitness = 0.0;       // accepted pairs / source points (Open3D's fitness)
  double inlier_rmse = 0.0;   // sqrt(mean |q - s|^2) over accepted pairs (Open3D's inlier_rmse)
  size_t found = 0;           // pairs the search made (before trimming / median / normals)
  float accepted_distance_m = 0.f;  // the distance limit that applied (after trim / median)
};

// Device-resident source and target of one registration scale. The target lives in its
// PointGrid (built once, shared); the source, its normals and covariances are uploaded once.
class IcpTerm {
 public:
  // source: CheckPointCloud(finite points, min 1). Normals are needed for kNormalShooting,
  // kCompatible and the normal-angle test (source) and for kPointToPlane (target: the grid's
  // cloud). Covariances (one per point, or empty) for kGicp. Throws kInvalidArgument on
  // mismatched sizes; the grid must be built on `context`'s backend.
  IcpTerm(Context& context, const PointCloud& source, std::shared_ptr<const PointGrid> target,
          std::vector<PackedCovariance> source_covariances = {},
          std::vector<PackedCovariance> target_covariances = {});
  ~IcpTerm();
  IcpTerm(IcpTerm&&) noexcept;
  IcpTerm& operator=(IcpTerm&&) noexcept;

  // Normal equations at T_target_source (maps source points into the target frame).
  IcpEvaluation Evaluate(const Eigen::Isometry3d& T_target_source, const IcpTermOptions& options);

  // The residuals of the pairs the last Evaluate accepted, at another pose (the pairs held fixed:
  // no search, no distance test; the normal-angle test still applies). One submit on Vulkan.
  // For the inner solve of an ICP iteration. Throws kInvalidArgument before any Evaluate.
  IcpEvaluation EvaluateWithLastPairs(const Eigen::Isometry3d& T_target_source);

  // The pairs a caller found (e.g. ray casts onto a mesh, the hits being the grid's points)
  // reduced at T_target_source as if an Evaluate there had accepted them: target_index holds one
  // target point index per source point (-1 = none); no search, distance test, trimming or
  // median. The metric, loss, loss_scale, normal-angle test and unpaired cost of `options` apply
  // (unpaired_cost < 0: search.max_distance_m^2). EvaluateWithLastPairs and LastCorrespondences
  // then use these pairs. Throws kInvalidArgument on a size mismatch or an index out of range.
  IcpEvaluation EvaluatePairs(const Eigen::Isometry3d& T_target_source,
                              const std::vector<int32_t>& target_index,
                              const IcpTermOptions& options);

  // The correspondences of the last Evaluate (one per source point, -1 = none), after every
  // rejection (rejected pairs are -1): for tests and tools. Downloads them on Vulkan.
  Correspondences LastCorrespondences();

  const PointCloud& source() const;
  const PointGrid& target() const;

  struct Storage;  // internal

 private:
  std::unique_ptr<Storage> storage_;
};

}  // namespace vkslam
