// Scan registration: the ICP family (Besl & McKay 1992; Chen & Medioni 1992; the variants of
// Rusinkiewicz & Levoy 2001; GICP, Segal et al. 2009), coarse to fine, on either backend.
//
// Register() aligns `source` to `target` from T_initial and returns T_target_source, the rigid
// transform that maps source points into the target frame (p_target = T p_source).
//
// Per scale (coarsest first; each starts from the previous scale's result):
//   1. both clouds are voxel-downsampled (VoxelDownsample, centroid per voxel) when
//      voxel_size_m > 0; the target gets a PointGrid with cells of max_distance_m;
//   2. normals (k-NN PCA within normal_radius_m, oriented toward the origin, i.e. the sensor)
//      where the metric or a rejection needs them and the cloud has none; GICP covariances
//      (k-NN, regularised to (epsilon, 1, 1)) for kGicp;
//   3. up to max_iterations ICP iterations, each: correspondence search at the current pose,
//      rejection, then the pose update of the method:
//        kPointToPoint  weighted closed form (Umeyama 1991) over the accepted pairs, weights the
//                       robust loss's IRLS weights;
//        kPointToPlane, kGicp  Ceres Levenberg-Marquardt on the SE(3) manifold over the accepted
//                       pairs held fixed, the pairs' normal equations reduced on the device
//                       (kernels/icp/icp_terms.h, host/solvers/dense_pose_solver.h);
//        kAffine        the closed-form point-to-plane solution for a 12-parameter affine map
//                       (one linear system), projected to the nearest rotation (polar
//                       decomposition) for the rigid result.
//   4. convergence (Open3D's criteria): the relative change of fitness and of inlier RMSE
//      both below the tolerances, or the update smaller than min_update (translation and
//      rotation), or max_iterations reached.
//
// Steps 3 and 4 are the one ICP loop (host/registration/icp_loop.h, internal) that every
// registration runs behind a pair provider: here the device correspondence search, in
// RegisterToMesh the ray casts; scan-to-map and multi-scan alignment plug in there.
// Scales for clouds of unknown size: SuggestRegistrationScales below (the CLI's default).
//
// Errors (vkslam::Error kInvalidArgument, naming the cloud or option): empty clouds, fewer
// than 3 finite points, non-finite points, |coordinate| beyond 1e6, a non-rigid or non-finite
// T_initial, bad options. A registration that finds too few pairs does not throw: it returns
// T_initial with converged = false and the reason in termination.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

#include "vkslam/engine/context.h"
#include "vkslam/engine/enum_names.h"
#include "vkslam/kernels/core/normal_equations.h"
#include "vkslam/kernels/core/point_cloud.h"
#include "vkslam/kernels/icp/icp_terms.h"
#include "vkslam/kernels/search/correspondences.h"

namespace vkslam {

enum class RegistrationMethod { kPointToPoint, kPointToPlane, kGicp, kAffine };
template <>
struct EnumNames<RegistrationMethod> {
  static constexpr const char* kWhat = "registration method";
  static constexpr NamedValue<RegistrationMethod> kTable[] = {
      {RegistrationMethod::kPointToPoint, "p2p"},
      {RegistrationMethod::kPointToPlane, "p2l"},
      {RegistrationMethod::kGicp, "gicp"},
      {RegistrationMethod::kAffine, "affine"}};
};

struct RegistrationScale {
  float voxel_size_m = 0.f;     // >= 0; 0 keeps the cloud as it is
  float max_distance_m = 0.05f; // > 0: largest correspondence distance
  int max_iterations = 30;      // >= 1

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

struct RegistrationOptions {
  RegistrationMethod method = RegistrationMethod::kPointToPlane;
  std::vector<RegistrationScale> scales = {RegistrationScale{}};  // coarsest first, non-empty
  RobustLoss loss = RobustLoss::kL2;
  float loss_scale = 0.f;  // <= 0: a third of the scale's max_distance_m (GICP: 2)
  CorrespondenceMode correspondence = CorrespondenceMode::kNearest;
  float trim_fraction = 0.f;
  float median_factor = 0.f;
  float max_normal_angle_deg = 180.f;
  // kCompatible: largest |intensity difference| of a pair (colours compare as luminance,
  // MatchingIntensities); infinity: no intensity test.
  float max_intensity_difference = INFINITY;
  int normal_neighbours = 20;    // k of the k-NN normals / covariances, in [3, 64]
  float normal_radius_m = 0.f;   // <= 0: 2 x the scale's voxel size, or max_distance_m if 0
  float gicp_epsilon = 1e-3f;
  // Convergence (Open3D's ICPConvergenceCriteria defaults).
  double relative_fitness = 1e-6;
  double relative_rmse = 1e-6;
  double min_update_translation_m = 1e-6;
  double min_update_rotation_deg = 1e-5;
  // LM iterations per ICP iteration on the pairs held fixed (p2l, GICP), >= 1. One, as Open3D
  // takes one Gauss-Newton step: more did not lower the ICP iteration count on the tests' and
  // bench's pairs, and each costs a reduction.
  int ceres_iterations = 1;
  // Vulkan: what the kNearest search walks (kernels/search/spatial_grid.h; kAuto: the tree on a
  // CPU device, the grid on a GPU).
  DeviceNearestStructure device_nearest = DeviceNearestStructure::kAuto;

  // Empty when every field is in range, else the first broken rule naming the field (scales
  // as "scales[i].field"). The fields the ICP term takes (loss, trim_fraction, ...) are held to
  // IcpTermOptions' ranges. RegisterToMesh's extra rules (no GICP, normal shooting) are
  // checked there.
  std::string Validate() const;
};

// Why a scale stopped (RegistrationScaleReport) or the finest scale did (RegistrationResult),
// the text reason beside it giving the numbers.
enum class RegistrationTermination {
  kNotRun,         // nothing ran (a default-constructed result)
  kSmallChange,    // converged: fitness and inlier RMSE changed by less than relative_fitness /
                   // relative_rmse
  kSmallUpdate,    // converged: the update was below min_update_translation_m and _rotation_deg
  kMaxIterations,  // max_iterations without convergence (not a failure)
  kTooFewPairs,    // failed: fewer than 6 accepted pairs (T: the pose before that step)
  kUpdateFailed,   // failed: the pose update failed (degenerate closed form, Ceres failure)
  kScaleSkipped,   // failed: fewer than 3 points after downsampling (the scale was left out)
};
template <>
struct EnumNames<RegistrationTermination> {
  static constexpr const char* kWhat = "registration termination";
  static constexpr NamedValue<RegistrationTermination> kTable[] = {
      {RegistrationTermination::kNotRun, "not run"},
      {RegistrationTermination::kSmallChange, "small change"},
      {RegistrationTermination::kSmallUpdate, "small update"},
      {RegistrationTermination::kMaxIterations, "max iterations"},
      {RegistrationTermination::kTooFewPairs, "too few pairs"},
      {RegistrationTermination::kUpdateFailed, "update failed"},
      {RegistrationTermination::kScaleSkipped, "scale skipped"}};
};
inline bool RegistrationConverged(RegistrationTermination t) {
  return t == RegistrationTermination::kSmallChange || t == RegistrationTermination::kSmallUpdate;
}
inline bool RegistrationFailed(RegistrationTermination t) {
  return t == RegistrationTermination::kTooFewPairs ||
         t == RegistrationTermination::kUpdateFailed ||
         t == RegistrationTermination::kScaleSkipped;
}

struct RegistrationScaleReport {
  size_t source_points = 0;
  size_t target_points = 0;
  int iterations = 0;
  double fitness = 0.0;
  double inlier_rmse = 0.0;
  RegistrationTermination reason = RegistrationTermination::kNotRun;
  std::string termination;  // the reason in words, with its numbers
  double time_ms = 0.0;     // wall time of the scale (downsampling and normals included)
};

struct RegistrationResult {
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();
  // kAffine: the affine map before the projection to a rotation (else T as a matrix).
  Eigen::Matrix4d affine = Eigen::Matrix4d::Identity();
  double fitness = 0.0;      // finest scale, at the result: accepted pairs / source points
  double inlier_rmse = 0.0;  // m
  int iterations = 0;        // over all scales
  // Gauss-Newton information of the pose at the result (the normal equations of the finest
  // scale's metric, in the left-perturbation coordinates of normal_equations.h: point-to-plane
  // for kPointToPlane and kAffine, point-to-point for kPointToPoint, GICP's for kGicp).
  Matrix6d information = Matrix6d::Zero();
  // Why the finest scale stopped; converged == RegistrationConverged(reason), failed ==
  // RegistrationFailed(reason) (T is then the pose before the failed step; max_iterations
  // without convergence is not a failure).
  RegistrationTermination reason = RegistrationTermination::kNotRun;
  bool converged = false;
  bool failed = false;
  std::string termination;  // the reason in words
  std::vector<RegistrationScaleReport> scales;
  double time_ms = 0.0;     // wall time of the call
};

RegistrationResult Register(Context& context, const PointCloud& source, const PointCloud& target,
                            const Eigen::Isometry3d& T_initial,
                            const RegistrationOptions& options = {});

// Default scales for Register() / RegisterToMesh() when the caller has none, adapted to the
// clouds' size and sampling (as KISS-ICP adapts its threshold rather than fixing metres):
//   spacing s = the larger of the two clouds' median nearest-neighbour distances (over 256
//               evenly strided points of each, against all its points, duplicates skipped);
//   extent  D = the larger of the two bounding-box diagonals;
//   fine voxel v = max(4 s, D / 400): about 4 x 4 points per voxel face on a surface, and never
//               finer than D / 400 (a LiDAR scan's median spacing is its dense along-ring spacing
//               near the sensor, far below the spacing that matters; D / 400 reproduces the
//               0.25 m fine voxel a Velodyne pair of ~95 m extent was tuned with);
//   scales    {voxel 2 v, max distance 12 v}, {voxel v, max distance 3 v}: the coarse distance
//             (6 coarse voxels) reaches a start ~10 % of an object's size off (the bunny at
//             10 deg / 2 cm), the fine one (3 voxels) keeps only pairs on the same surface.
// Measured (tests/host/registration): every Stanford bunny pair within 0.4 deg / 1.2 mm from a
// 10 deg / 2 cm start; the Velodyne and TUM pairs as with the fixed LiDAR-scale defaults.
// Cost: O(256 x points) distance tests per cloud, single-threaded (~10 ms per 100k points).
// max_iterations stays the RegistrationScale default. Throws kInvalidArgument on a cloud that
// fails CheckPointCloud (min 3 points).
struct SuggestedScales {
  std::vector<RegistrationScale> scales;  // coarsest first
  double spacing_m = 0.0;                 // s above
  double extent_m = 0.0;                  // D above
};
SuggestedScales SuggestRegistrationScales(const PointCloud& source, const PointCloud& target);

}  // namespace vkslam
