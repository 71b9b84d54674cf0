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
// Errors (vkslam::Error kInvalidArgument, naming the cloud or option): empty clouds, fewer
// than 3 finite points, non-finite points, |coordinate| beyond 1e6, a non-rigid or non-finite
// T_initial, bad options. A registration that finds too few pairs does not throw: it returns
// T_initial with converged = false and the reason in termination.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "vkslam/engine/context.h"
#include "vkslam/kernels/search/correspondences.h"
#include "vkslam/kernels/icp/icp_terms.h"
#include "vkslam/kernels/core/normal_equations.h"
#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {

enum class RegistrationMethod { kPointToPoint, kPointToPlane, kGicp, kAffine };
const char* RegistrationMethodName(RegistrationMethod method);
// "p2p", "p2l", "gicp", "affine"; throws kInvalidArgument otherwise.
RegistrationMethod ParseRegistrationMethod(const std::string& text);

struct RegistrationScale {
  float voxel_size_m = 0.f;     // >= 0; 0 keeps the cloud as it is
  float max_distance_m = 0.05f; // > 0: largest correspondence distance
  int max_iterations = 30;      // >= 1
};

struct RegistrationOptions {
  RegistrationMethod method = RegistrationMethod::kPointToPlane;
  std::vector<RegistrationScale> scales = {RegistrationScale{}};  // coarsest first, non-empty
  IcpLoss loss = IcpLoss::kL2;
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
};

struct RegistrationScaleReport {
  size_t source_points = 0;
  size_t target_points = 0;
  int iterations = 0;
  double fitness = 0.0;
  double inlier_rmse = 0.0;
  std::string termination;
};

struct RegistrationResult {
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();
  // kAffine: the affine map before the projection to a rotation (else T as a matrix).
  Eigen::Matrix4d affine = Eigen::Matrix4d::Identity();
  double fitness = 0.0;      // finest scale, at the result: accepted pairs / source points
  double inlier_rmse = 0.0;  // m
  int iterations = 0;        // over all scales
  // Gauss-Newton information of the pose at the result (point-to-plane normal equations of
  // the finest scale, in the left-perturbation coordinates of normal_equations.h; for
  // kPointToPoint and kAffine the point-to-point ones).
  Matrix6d information = Matrix6d::Zero();
  bool converged = false;   // a convergence test held on the finest scale
  // The finest scale stopped on too few pairs or a failed pose update (T is then the pose
  // before that step); max_iterations without convergence is not a failure.
  bool failed = false;
  std::string termination;  // why the finest scale stopped
  std::vector<RegistrationScaleReport> scales;
  double seconds = 0.0;     // wall time of the call
};

RegistrationResult Register(Context& context, const PointCloud& source, const PointCloud& target,
                            const Eigen::Isometry3d& T_initial,
                            const RegistrationOptions& options = {});

}  // namespace vkslam
