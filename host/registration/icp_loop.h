// Internal: the one ICP loop behind every registration (Register, RegisterToMesh) and the seam
// that later registration-like capabilities (scan-to-map, multi-scan alignment, LiDAR odometry)
// plug into. Not installed.
//
// The loop owns everything that is the same whatever the pairs are: the scales (coarsest first,
// each from the previous scale's pose), the iterations, the pose update of the method
// (kPointToPoint: weighted Umeyama over the accepted pairs; kAffine: the closed-form affine
// point-to-plane fit, projected to a rotation; kPointToPlane, kGicp: Ceres LM on the SE(3)
// manifold over the pairs held fixed, their normal equations from the provider), Open3D's
// convergence tests, too-few-pairs and failed-update handling, the result and its timing.
//
// A capability supplies, per scale, an IcpPairProvider: given the current pose it makes the
// pairs (search, rays, a map lookup, ...), rejects what it rejects and reduces the accepted
// ones to normal equations (kernels/icp's reduction: IcpTerm::Evaluate for searched pairs,
// IcpTerm::EvaluatePairs for pairs found elsewhere); it then serves the same pairs held fixed at
// other poses (the Ceres inner solve) and, for the closed forms, as host arrays.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "vkslam/host/registration/icp_registration.h"
#include "vkslam/kernels/icp/icp_terms.h"

namespace vkslam {
namespace internal {

// The accepted pairs of the last Evaluate: a = T p (source point at the pose it was paired at,
// target frame), b the target point, normals the target normals at b (empty when the target has
// none); index-aligned. The loop derives the IRLS weights from them.
struct IcpHostPairs {
  std::vector<Eigen::Vector3d> a, b, normals;
};

class IcpPairProvider {
 public:
  virtual ~IcpPairProvider() = default;
  // Make and reduce the pairs at T_target_source. equations.count = accepted pairs,
  // fitness = accepted / source points, inlier_rmse over the accepted pairs (m).
  virtual IcpEvaluation Evaluate(const Eigen::Isometry3d& T_target_source) = 0;
  // The last Evaluate's pairs held fixed, at another pose.
  virtual NormalEquations EvaluateFixed(const Eigen::Isometry3d& T_target_source) = 0;
  // The last Evaluate's pairs on the host (T: the pose of that Evaluate).
  virtual IcpHostPairs HostPairs(const Eigen::Isometry3d& T_target_source) = 0;
};

// One scale's provider, or null with *skip saying why the scale is left out (e.g. too few
// points after downsampling). Fills report->source_points / target_points.
using IcpScaleSetup = std::function<std::unique_ptr<IcpPairProvider>(
    const RegistrationScale& scale, RegistrationScaleReport* report, std::string* skip)>;

// The loss and its scale that the pairs of `scale` are weighted with (RegistrationOptions'
// loss_scale <= 0: GICP 2, else a third of the scale's max distance).
IcpTermOptions IcpScaleTermOptions(const RegistrationOptions& options,
                                   const RegistrationScale& scale);

// Runs every scale of options (already checked) from T_initial (already checked) and returns
// the result, time included.
RegistrationResult RunIcp(const RegistrationOptions& options, const Eigen::Isometry3d& T_initial,
                          const IcpScaleSetup& setup);

}  // namespace internal
}  // namespace vkslam
