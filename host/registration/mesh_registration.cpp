// RegisterToMesh(): ICP onto a triangle mesh with ray-cast (normal shooting) pairs.
#include "vkslam/host/registration/mesh_registration.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/host/registration/icp_loop.h"
#include "vkslam/host/registration/icp_registration_internal.h"
#include "vkslam/kernels/icp/icp_terms.h"
#include "vkslam/kernels/search/spatial_grid.h"
#include "vkslam/kernels/points/point_normals.h"
#include "vkslam/kernels/points/voxel_downsample.h"

namespace vkslam {
namespace {

// Ray casts at T (normal shooting, scale.max_distance_m each way, the normal angle tested as
// lines by the ray caster), then trimming and the median test on |distance|; the accepted hits
// become the target points of an IcpTerm whose reduction (kernels/icp, IcpTerm::EvaluatePairs)
// gives the normal equations, as for the device search's pairs.
class RayPairs final : public internal::IcpPairProvider {
 public:
  RayPairs(Context& context, const MeshRaycaster& mesh, PointCloud cloud,
           const RegistrationOptions& o, const RegistrationScale& scale)
      : context_(context),
        mesh_(mesh),
        cloud_(std::move(cloud)),
        shooting_{scale.max_distance_m, o.max_normal_angle_deg},
        trim_fraction_(o.trim_fraction),
        median_factor_(o.median_factor),
        options_(internal::IcpScaleTermOptions(o, scale)) {
    // The rejections are the ray caster's and this class's: the term only reduces.
    options_.trim_fraction = 0.f;
    options_.median_factor = 0.f;
    options_.max_normal_angle_deg = 180.f;
  }

  IcpEvaluation Evaluate(const Eigen::Isometry3d& T) override {
    const MeshCorrespondences c = mesh_.ShootNormals(cloud_, T, shooting_);
    const float limit = AcceptedDistance(c);
    std::vector<Eigen::Vector3f> points, normals;
    std::vector<int32_t> target_index(cloud_.size(), -1);
    for (size_t i = 0; i < c.triangle_index.size(); ++i) {
      if (c.triangle_index[i] < 0 || !(std::abs(c.distance_m[i]) <= limit)) continue;
      target_index[i] = int32_t(points.size());
      points.push_back(c.points[i]);
      normals.push_back(c.normals[i]);
    }
    PointCloud hits = MakePointCloud(std::move(points));
    hits.normals = std::move(normals);
    if (hits.empty()) {
      // Nothing to reduce: every point costs the unpaired cost, as in the term.
      term_.reset();
      const double d = shooting_.max_distance_m;
      IcpEvaluation none;
      none.equations.candidates = int64_t(cloud_.size());
      none.equations.cost = d * d * double(cloud_.size());
      return none;
    }
    // The hits are never searched: the grid only holds them (cells large enough for any
    // coordinate the source check allows).
    auto grid = std::make_shared<PointGrid>(
        context_, hits, PointGridOptions{std::max(shooting_.max_distance_m, 1.f)});
    term_ = std::make_unique<IcpTerm>(context_, cloud_, std::move(grid));
    return term_->EvaluatePairs(T, target_index, options_);
  }

  NormalEquations EvaluateFixed(const Eigen::Isometry3d& T) override {
    return term_->EvaluateWithLastPairs(T).equations;
  }

  internal::IcpHostPairs HostPairs(const Eigen::Isometry3d& T) override {
    internal::IcpHostPairs pairs;
    if (!term_) return pairs;
    const Correspondences c = term_->LastCorrespondences();
    const PointCloud& hits = term_->target().target();
    for (size_t i = 0; i < c.target_index.size(); ++i) {
      const int32_t k = c.target_index[i];
      if (k < 0) continue;
      pairs.a.push_back(T * cloud_.points[i].cast<double>());
      pairs.b.push_back(hits.points[size_t(k)].cast<double>());
      pairs.normals.push_back(hits.normals[size_t(k)].cast<double>());
    }
    return pairs;
  }

 private:
  // The |distance| limit: the ray length, lowered by trimming and the median rule.
  float AcceptedDistance(const MeshCorrespondences& c) const {
    float limit = shooting_.max_distance_m;
    if (trim_fraction_ <= 0.f && median_factor_ <= 0.f) return limit;
    std::vector<float> sorted;
    for (size_t i = 0; i < c.triangle_index.size(); ++i) {
      if (c.triangle_index[i] >= 0) sorted.push_back(std::abs(c.distance_m[i]));
    }
    if (sorted.empty()) return limit;
    std::sort(sorted.begin(), sorted.end());
    if (trim_fraction_ > 0.f) {
      const size_t keep = size_t(std::floor(double(sorted.size()) * (1.0 - trim_fraction_)));
      limit = keep == 0 ? -1.f : std::min(limit, sorted[keep - 1]);
    }
    if (median_factor_ > 0.f) limit = std::min(limit, median_factor_ * sorted[(sorted.size() - 1) / 2]);
    return limit;
  }

  Context& context_;
  const MeshRaycaster& mesh_;
  const PointCloud cloud_;
  const MeshShootingOptions shooting_;
  const float trim_fraction_, median_factor_;
  IcpTermOptions options_;
  std::unique_ptr<IcpTerm> term_;  // the last Evaluate's pairs (null: none)
};

}  // namespace

RegistrationResult RegisterToMesh(Context& context, const PointCloud& source,
                                  const MeshRaycaster& target, const Eigen::Isometry3d& T_initial,
                                  const RegistrationOptions& o) {
  internal::CheckRegistrationOptions(o);
  if (o.method == RegistrationMethod::kGicp) {
    ThrowInvalidArgument("RegisterToMesh: GICP needs target point covariances, which a mesh does not have "
            "(use p2l, p2p or affine)");
  }
  if (o.correspondence != CorrespondenceMode::kNormalShooting) {
    ThrowInvalidArgument("RegisterToMesh: options.correspondence must be kNormalShooting (a mesh target's "
            "pairs are ray casts along the source normals)");
  }
  PointCloudRequirements req;
  req.min_points = 3;
  CheckPointCloud(source, "source cloud", req);
  internal::CheckRigidPose(T_initial);

  const auto setup = [&](const RegistrationScale& scale, RegistrationScaleReport* report,
                         std::string* skip) -> std::unique_ptr<internal::IcpPairProvider> {
    PointCloud cloud = scale.voxel_size_m > 0.f ? VoxelDownsample(context, source, scale.voxel_size_m)
                                                : source;
    report->source_points = cloud.size();
    report->target_points = target.triangles();
    if (cloud.size() < 3) {
      *skip = "fewer than 3 points after downsampling";
      return nullptr;
    }
    if (!cloud.has_normals()) {
      const float radius = o.normal_radius_m > 0.f     ? o.normal_radius_m
                           : scale.voxel_size_m > 0.f ? 2.f * scale.voxel_size_m
                                                      : scale.max_distance_m;
      cloud.normals = EstimatePointNormals(
                          context, cloud.points,
                          internal::Neighbours(context, cloud, o.normal_neighbours, radius))
                          .normals;
    }
    return std::make_unique<RayPairs>(context, target, std::move(cloud), o, scale);
  };
  return internal::RunIcp(o, T_initial, setup);
}

}  // namespace vkslam
