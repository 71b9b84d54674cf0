// Internal: the parts of Register() that the mesh registration shares (option checks, the
// density-adapted search grid, k-NN neighbourhoods). Not installed.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include <Eigen/Geometry>

#include "vkslam/engine/context.h"
#include "vkslam/host/solvers/dense_pose_solver.h"
#include "vkslam/host/registration/icp_registration.h"
#include "vkslam/kernels/points/point_normals.h"
#include "vkslam/kernels/search/spatial_grid.h"

namespace vkslam {
namespace internal {

// Throw kInvalidArgument naming the option / the pose, as Register() does.
void CheckRegistrationOptions(const RegistrationOptions& options);
void CheckRigidPose(const Eigen::Isometry3d& T_initial);

double RotationAngleDeg(const Eigen::Matrix3d& R);

// The target grid of searches within radius_m (cells follow the density on the CPU).
std::shared_ptr<const PointGrid> SearchGrid(Context& context, const PointCloud& target,
                                            float radius_m);
// The k-NN neighbourhoods of a cloud's own points within radius_m.
NeighbourLists Neighbours(Context& context, const PointCloud& cloud, int k, float radius_m);

// What one ICP iteration loop needs to know about an evaluation at a pose.
struct LoopEvaluation {
  int64_t pairs = 0;  // accepted pairs
  double fitness = 0.0;
  double inlier_rmse = 0.0;
};
// A pose update from the pairs of the last evaluation; `failure` empty when it worked.
struct LoopUpdate {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  Eigen::Matrix4d affine = Eigen::Matrix4d::Identity();
  std::string failure;
};

// One scale's ICP iterations (Register's steps 3 and 4): evaluate at *T, then up to
// scale.max_iterations times update, evaluate again and test Open3D's convergence criteria. It
// stops as failed on too few pairs (< 6) or a failed update. Completes `report` (iterations,
// fitness, inlier RMSE, termination), appends it to result->scales and sets the result's
// iterations (added), fitness, inlier_rmse, converged, failed and termination; the caller
// sets the information matrix.
void RunScaleIterations(const RegistrationScale& scale, const RegistrationOptions& options,
                        const std::function<LoopEvaluation(const Eigen::Isometry3d&)>& evaluate,
                        const std::function<LoopUpdate(const Eigen::Isometry3d&)>& update,
                        Eigen::Isometry3d* T, Eigen::Matrix4d* affine,
                        RegistrationScaleReport report, RegistrationResult* result);

// Ceres options of one ICP pose update on pairs held fixed: ceres_iterations LM steps, no
// failure tests (the ICP loop judges the pairs).
DenseSolverOptions IcpStepSolverOptions(int ceres_iterations);

// A scale left out (too few points after downsampling): recorded as failed.
void SkipScale(RegistrationScaleReport report, const std::string& why, RegistrationResult* result);

}  // namespace internal
}  // namespace vkslam
