// RegisterToMesh(): ICP onto a triangle mesh with ray-cast (normal shooting) pairs.
#include "vkslam/host/registration/mesh_registration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/host/solvers/closed_form_registration.h"
#include "vkslam/host/solvers/dense_pose_solver.h"
#include "vkslam/host/registration/icp_registration_internal.h"
#include "vkslam/kernels/points/point_normals.h"
#include "vkslam/kernels/points/voxel_downsample.h"

namespace vkslam {
namespace {

// One scale's accepted pairs: source point index, hit point and face normal (target frame).
struct MeshPairs {
  std::vector<size_t> source_index;
  std::vector<Eigen::Vector3d> hit, normal;
  double fitness = 0.0;
  double inlier_rmse = 0.0;
};

struct Settings {
  RegistrationMethod method;
  IcpLoss loss;
  float loss_scale;
  float max_distance_m;
  float trim_fraction;
  float median_factor;
  MeshShootingOptions shooting;
};

// Ray casts at T, then trimming and the median test on |distance|.
MeshPairs Shoot(const MeshRaycaster& mesh, const PointCloud& cloud, const Eigen::Isometry3d& T,
                const Settings& s) {
  const MeshCorrespondences c = mesh.ShootNormals(cloud, T, s.shooting);
  std::vector<float> distances;
  for (size_t i = 0; i < c.triangle_index.size(); ++i) {
    if (c.triangle_index[i] >= 0) distances.push_back(std::abs(c.distance_m[i]));
  }
  float limit = s.max_distance_m;
  if (!distances.empty() && (s.trim_fraction > 0.f || s.median_factor > 0.f)) {
    std::vector<float> sorted = distances;
    std::sort(sorted.begin(), sorted.end());
    if (s.trim_fraction > 0.f) {
      const size_t keep = size_t(std::floor(double(sorted.size()) * (1.0 - s.trim_fraction)));
      limit = keep == 0 ? -1.f : std::min(limit, sorted[keep - 1]);
    }
    if (s.median_factor > 0.f) {
      limit = std::min(limit, s.median_factor * sorted[(sorted.size() - 1) / 2]);
    }
  }
  MeshPairs pairs;
  double sum2 = 0.0;
  for (size_t i = 0; i < c.triangle_index.size(); ++i) {
    if (c.triangle_index[i] < 0 || !(std::abs(c.distance_m[i]) <= limit)) continue;
    pairs.source_index.push_back(i);
    pairs.hit.push_back(c.points[i].cast<double>());
    pairs.normal.push_back(c.normals[i].cast<double>());
    sum2 += double(c.distance_m[i]) * double(c.distance_m[i]);
  }
  const size_t n = pairs.source_index.size();
  pairs.fitness = cloud.empty() ? 0.0 : double(n) / double(cloud.size());
  pairs.inlier_rmse = n == 0 ? 0.0 : std::sqrt(sum2 / double(n));
  return pairs;
}

// Point-to-plane normal equations of the pairs held fixed at pose T (normal_equations.h's left
// perturbation: J = [n, q x n] for r = n . (q - s)), with the truncated cost of Register().
NormalEquations PointToPlane(const PointCloud& cloud, const MeshPairs& pairs,
                             const Eigen::Isometry3d& T, const Settings& s) {
  NormalEquations e;
  for (size_t k = 0; k < pairs.source_index.size(); ++k) {
    const Eigen::Vector3d q = T * cloud.points[pairs.source_index[k]].cast<double>();
    const Eigen::Vector3d& n = pairs.normal[k];
    const double r = n.dot(q - pairs.hit[k]);
    Vector6d J;
    J << n, q.cross(n);
    const float e2 = float(r * r);
    const double w = IcpLossWeight(s.loss, s.loss_scale, e2);
    e.H += w * J * J.transpose();
    e.g += w * r * J;
    e.cost += IcpLossCost(s.loss, s.loss_scale, e2);
  }
  e.count = int64_t(pairs.source_index.size());
  e.candidates = int64_t(cloud.size());
  e.cost += double(s.max_distance_m) * s.max_distance_m * double(e.candidates - e.count);
  return e;
}

class MeshPairsProblem final : public DenseAlignmentProblem {
 public:
  MeshPairsProblem(const PointCloud& cloud, const MeshPairs& pairs, const Settings& s)
      : cloud_(cloud), pairs_(pairs), s_(s) {}
  int levels() const override { return 1; }
  NormalEquations Evaluate(int, const Eigen::Isometry3d& T) override {
    return PointToPlane(cloud_, pairs_, T, s_);
  }

 private:
  const PointCloud& cloud_;
  const MeshPairs& pairs_;
  const Settings& s_;
};


internal::LoopUpdate ComputeUpdate(const PointCloud& cloud, const MeshPairs& pairs, const Eigen::Isometry3d& T,
                     const Settings& s, int ceres_iterations) {
  if (s.method == RegistrationMethod::kPointToPlane) {
    MeshPairsProblem problem(cloud, pairs, s);
    const DenseSolverOptions solver = internal::IcpStepSolverOptions(ceres_iterations);
    const DenseSolveResult r = SolveDenseAlignment(problem, T, solver);
    if (r.failed) return {T, T.matrix(), r.message};
    return {r.T_current_reference, r.T_current_reference.matrix(), ""};
  }
  std::vector<Eigen::Vector3d> a;
  std::vector<double> weights;
  for (size_t k = 0; k < pairs.source_index.size(); ++k) {
    a.push_back(T * cloud.points[pairs.source_index[k]].cast<double>());
    const Eigen::Vector3d d = a.back() - pairs.hit[k];
    const double e2 = s.method == RegistrationMethod::kAffine ? std::pow(pairs.normal[k].dot(d), 2)
                                                               : d.squaredNorm();
    weights.push_back(IcpLossWeight(s.loss, s.loss_scale, float(e2)));
  }
  if (s.method == RegistrationMethod::kPointToPoint) {
    const RigidFit fit = FitRigidPointToPoint(a, pairs.hit, &weights);
    if (fit.degenerate) return {T, T.matrix(), "degenerate point-to-point pairs"};
    const Eigen::Isometry3d next = fit.T * T;
    return {next, next.matrix(), ""};
  }
  const AffineFit fit = FitAffinePointToPlane(a, pairs.hit, pairs.normal, &weights);
  if (fit.degenerate) {
    return {T, T.matrix(),
            "affine point-to-plane system has rank " + std::to_string(fit.rank) + " < 12"};
  }
  Eigen::Matrix4d step = Eigen::Matrix4d::Identity();
  step.topLeftCorner<3, 3>() = fit.A;
  step.topRightCorner<3, 1>() = fit.t;
  return {fit.T_rigid * T, step * T.matrix(), ""};
}

}  // namespace

RegistrationResult RegisterToMesh(Context& context, const PointCloud& source,
                                  const MeshRaycaster& target, const Eigen::Isometry3d& T_initial,
                                  const RegistrationOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  internal::CheckRegistrationOptions(o);
  if (o.method == RegistrationMethod::kGicp) {
    ThrowInvalidArgument("RegisterToMesh: GICP needs target point covariances, which a mesh does not have "
            "(use p2l, p2p or affine)");
  }
  if (o.correspondence != CorrespondenceMode::kNormalShooting) {
    ThrowInvalidArgument("RegisterToMesh: options.correspondence must be kNormalShooting (a mesh target's "
            "pairs are ray casts along the source normals)");
  }
  if (!(o.trim_fraction >= 0.f && o.trim_fraction < 1.f)) {
    ThrowInvalidArgument("RegistrationOptions::trim_fraction must be in [0, 1)");
  }
  if (!(o.median_factor >= 0.f) || !std::isfinite(o.median_factor)) {
    ThrowInvalidArgument("RegistrationOptions::median_factor must be 0 (off) or > 0");
  }
  if (!(o.max_normal_angle_deg > 0.f && o.max_normal_angle_deg <= 180.f)) {
    ThrowInvalidArgument("RegistrationOptions::max_normal_angle_deg must be in (0, 180]");
  }
  PointCloudRequirements req;
  req.min_points = 3;
  CheckPointCloud(source, "source cloud", req);
  internal::CheckRigidPose(T_initial);

  RegistrationResult result;
  Eigen::Isometry3d T = T_initial;
  Eigen::Matrix4d affine = T.matrix();
  for (const RegistrationScale& scale : o.scales) {
    PointCloud cloud = scale.voxel_size_m > 0.f ? VoxelDownsample(context, source, scale.voxel_size_m)
                                                : source;
    RegistrationScaleReport report;
    report.source_points = cloud.size();
    report.target_points = target.triangles();
    if (cloud.size() < 3) {
      internal::SkipScale(report, "fewer than 3 points after downsampling", &result);
      continue;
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
    Settings s{o.method,
               o.loss,
               o.loss_scale > 0.f ? o.loss_scale : scale.max_distance_m / 3.f,
               scale.max_distance_m,
               o.trim_fraction,
               o.median_factor,
               {scale.max_distance_m, o.max_normal_angle_deg}};
    MeshPairs pairs;
    const auto evaluate = [&](const Eigen::Isometry3d& pose) {
      pairs = Shoot(target, cloud, pose, s);
      return internal::LoopEvaluation{int64_t(pairs.source_index.size()), pairs.fitness,
                                      pairs.inlier_rmse};
    };
    const auto update = [&](const Eigen::Isometry3d& pose) {
      return ComputeUpdate(cloud, pairs, pose, s, o.ceres_iterations);
    };
    internal::RunScaleIterations(scale, o, evaluate, update, &T, &affine, report, &result);
    result.information = PointToPlane(cloud, pairs, T, s).H;
  }
  result.T_target_source = T;
  result.affine = affine;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace vkslam
