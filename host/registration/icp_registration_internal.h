// Internal: the parts of Register() that the mesh registration shares (option checks, the
// density-adapted search grid, k-NN neighbourhoods); the loop itself is icp_loop.h. Not
// installed.
#pragma once

#include <memory>
#include <string>

#include <Eigen/Geometry>

#include "vkslam/engine/context.h"
#include "vkslam/host/registration/icp_registration.h"
#include "vkslam/kernels/points/point_normals.h"
#include "vkslam/kernels/search/spatial_grid.h"

namespace vkslam {
namespace internal {

// Throw kInvalidArgument naming the option / the pose, as Register() does.
void CheckRegistrationOptions(const RegistrationOptions& options);
void CheckRigidPose(const Eigen::Isometry3d& T_initial);

// The target grid of searches within radius_m (cells follow the density on the CPU).
std::shared_ptr<const PointGrid> SearchGrid(Context& context, const PointCloud& target,
                                            float radius_m);
// The k-NN neighbourhoods of a cloud's own points within radius_m.
NeighbourLists Neighbours(Context& context, const PointCloud& cloud, int k, float radius_m);

}  // namespace internal
}  // namespace vkslam
