// Registration of a point cloud onto a triangle mesh: ICP whose pairs are Embree ray casts along
// the source normals (normal shooting, host/geometry/mesh_raycaster.h), so each source point is paired
// with the exact surface point on its normal line rather than with a sample of the surface.
//
// RegisterToMesh() runs Register()'s loop (host/registration/icp_loop.h) with the ray casts as its
// pair provider; the accepted pairs are reduced by kernels/icp's reduction (IcpTerm::EvaluatePairs,
// float sums as for Register's pairs). The differences from Register():
//   - options.correspondence must be kNormalShooting (the only search a mesh target has);
//   - per scale only the source is voxel-downsampled; scale.max_distance_m is the ray length
//     each way; source normals come from k-NN PCA (normal_neighbours, normal_radius_m) where
//     the cloud has none;
//   - rejection: trim_fraction and median_factor on the ray distance, max_normal_angle_deg
//     between the rotated source normal and the hit face (as lines);
//   - methods: kPointToPlane (Ceres on the pairs held fixed, robust losses as Register),
//     kPointToPoint (closed form onto the hit points), kAffine; kGicp is refused (a mesh has no
//     point covariances).
//   - information: the finest scale's normal equations of the method's metric at the result
//     (point-to-point for kPointToPoint), as Register().
// The result is Register()'s RegistrationResult; target_points in the scale reports is the
// mesh's triangle count. Fitness and inlier RMSE are over the pairs, as Open3D reports them.
//
// Errors (vkslam::Error, kInvalidArgument): Register()'s for the options, the source and
// T_initial; kGicp; a correspondence mode other than kNormalShooting.
#pragma once

#include <Eigen/Geometry>

#include "vkslam/engine/context.h"
#include "vkslam/host/registration/icp_registration.h"
#include "vkslam/host/geometry/mesh_raycaster.h"

namespace vkslam {

RegistrationResult RegisterToMesh(Context& context, const PointCloud& source,
                                  const MeshRaycaster& target, const Eigen::Isometry3d& T_initial,
                                  const RegistrationOptions& options);

}  // namespace vkslam
