// Register(): the coarse-to-fine ICP loop over the device kernels (voxel grid, k-NN normals,
// correspondence search and reduction) with a closed-form or Ceres pose update per iteration.
#include "vkslam/host/registration/icp_registration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "vkslam/engine/error.h"
#include "vkslam/host/solvers/closed_form_registration.h"
#include "vkslam/host/solvers/dense_pose_solver.h"
#include "vkslam/host/registration/icp_registration_internal.h"
#include "vkslam/kernels/points/point_normals.h"
#include "vkslam/kernels/search/spatial_grid.h"
#include "vkslam/kernels/points/voxel_downsample.h"

namespace vkslam {
namespace {

}  // namespace

namespace internal {

void CheckRegistrationOptions(const RegistrationOptions& o) {
  if (o.scales.empty()) ThrowInvalidArgument("RegistrationOptions::scales is empty");
  for (size_t i = 0; i < o.scales.size(); ++i) {
    const RegistrationScale& s = o.scales[i];
    const std::string name = "RegistrationOptions::scales[" + std::to_string(i) + "].";
    if (!(s.voxel_size_m >= 0.f) || !std::isfinite(s.voxel_size_m)) {
      ThrowInvalidArgument(name + "voxel_size_m = " + std::to_string(s.voxel_size_m) + " must be >= 0");
    }
    if (!(s.max_distance_m > 0.f) || !std::isfinite(s.max_distance_m)) {
      ThrowInvalidArgument(name + "max_distance_m = " + std::to_string(s.max_distance_m) + " must be > 0");
    }
    if (s.max_iterations < 1) {
      ThrowInvalidArgument(name + "max_iterations = " + std::to_string(s.max_iterations) + " must be >= 1");
    }
  }
  if (o.normal_neighbours < 3 || o.normal_neighbours > 64) {
    ThrowInvalidArgument("RegistrationOptions::normal_neighbours = " + std::to_string(o.normal_neighbours) +
            " must be in [3, 64]");
  }
  if (!std::isfinite(o.normal_radius_m)) ThrowInvalidArgument("RegistrationOptions::normal_radius_m is not finite");
  if (!(o.gicp_epsilon > 0.f && o.gicp_epsilon <= 1.f)) {
    ThrowInvalidArgument("RegistrationOptions::gicp_epsilon = " + std::to_string(o.gicp_epsilon) +
            " must be in (0, 1]");
  }
  if (o.ceres_iterations < 1) ThrowInvalidArgument("RegistrationOptions::ceres_iterations must be >= 1");
  if (!(o.relative_fitness >= 0) || !(o.relative_rmse >= 0) ||
      !(o.min_update_translation_m >= 0) || !(o.min_update_rotation_deg >= 0)) {
    ThrowInvalidArgument("RegistrationOptions: convergence tolerances must be >= 0");
  }
}

void CheckRigidPose(const Eigen::Isometry3d& T) {
  const Eigen::Matrix4d& m = T.matrix();
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  if (!m.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() >
                            1e-6 ||
      R.determinant() < 0 || m.row(3) != Eigen::RowVector4d(0, 0, 0, 1)) {
    ThrowInvalidArgument("T_initial is not a finite rigid transform (R^T R = I within 1e-6, det R = +1, "
            "last row 0 0 0 1)");
  }
}

double RotationAngleDeg(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(R).angle() * 180.0 / M_PI;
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

void RunScaleIterations(const RegistrationScale& scale, const RegistrationOptions& o,
                        const std::function<LoopEvaluation(const Eigen::Isometry3d&)>& evaluate,
                        const std::function<LoopUpdate(const Eigen::Isometry3d&)>& update,
                        Eigen::Isometry3d* T, Eigen::Matrix4d* affine,
                        RegistrationScaleReport report, RegistrationResult* result) {
  LoopEvaluation eval = evaluate(*T);
  report.termination = "max_iterations reached";
  bool converged = false, failed = false;
  for (int it = 0; it < scale.max_iterations; ++it) {
    if (eval.pairs < 6) {
      report.termination = "too few pairs (" + std::to_string(eval.pairs) + ") within " +
                            std::to_string(scale.max_distance_m) + " m";
      failed = true;
      break;
    }
    const LoopUpdate u = update(*T);
    if (!u.failure.empty()) {
      report.termination = "pose update failed: " + u.failure;
      failed = true;
      break;
    }
    const Eigen::Isometry3d step = u.T * T->inverse();
    *T = u.T;
    *affine = u.affine;
    ++report.iterations;
    const LoopEvaluation next = evaluate(*T);
    const bool small_change = std::abs(next.fitness - eval.fitness) < o.relative_fitness &&
                              std::abs(next.inlier_rmse - eval.inlier_rmse) < o.relative_rmse;
    const bool small_step = step.translation().norm() < o.min_update_translation_m &&
                            RotationAngleDeg(step.linear()) < o.min_update_rotation_deg;
    eval = next;
    if (small_change || small_step) {
      report.termination = small_change ? "relative fitness and RMSE change below tolerance"
                                         : "update below tolerance";
      converged = true;
      break;
    }
  }
  report.fitness = eval.fitness;
  report.inlier_rmse = eval.inlier_rmse;
  result->iterations += report.iterations;
  result->fitness = eval.fitness;
  result->inlier_rmse = eval.inlier_rmse;
  result->converged = converged;
  result->failed = failed;
  result->termination = report.termination;
  result->scales.push_back(report);
}

DenseSolverOptions IcpStepSolverOptions(int ceres_iterations) {
  DenseSolverOptions solver;
  solver.max_iterations = {ceres_iterations};
  solver.min_inliers = 3;
  solver.min_inlier_ratio = 0.0;
  solver.max_translation_m = std::numeric_limits<double>::infinity();
  solver.max_rotation_deg = std::numeric_limits<double>::infinity();
  solver.min_eigenvalue_ratio = 0.0;
  return solver;
}

void SkipScale(RegistrationScaleReport report, const std::string& why, RegistrationResult* result) {
  report.termination = why;
  result->failed = true;
  result->converged = false;
  result->termination = why;
  result->scales.push_back(report);
}

}  // namespace internal

using internal::Neighbours;
using internal::RotationAngleDeg;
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

IcpTermOptions TermOptions(const RegistrationOptions& o, const RegistrationScale& scale) {
  IcpTermOptions t;
  switch (o.method) {
    case RegistrationMethod::kPointToPoint: t.metric = IcpMetric::kPointToPoint; break;
    case RegistrationMethod::kGicp: t.metric = IcpMetric::kGicp; break;
    default: t.metric = IcpMetric::kPointToPlane; break;
  }
  t.loss = o.loss;
  t.loss_scale = o.loss_scale > 0.f ? o.loss_scale
                 : t.metric == IcpMetric::kGicp ? 2.f
                                                : scale.max_distance_m / 3.f;
  t.search.mode = o.correspondence;
  t.search.max_distance_m = scale.max_distance_m;
  t.search.max_normal_angle_deg = o.max_normal_angle_deg < 180.f ? o.max_normal_angle_deg : 30.f;
  t.search.max_intensity_difference = o.max_intensity_difference;
  t.trim_fraction = o.trim_fraction;
  t.median_factor = o.median_factor;
  t.max_normal_angle_deg = o.max_normal_angle_deg;
  return t;
}

// The accepted pairs of the last evaluation as (T p, s, n_s, IRLS weight) for the closed forms.
struct HostPairs {
  std::vector<Eigen::Vector3d> a, b, normals;
  std::vector<double> weights;
};

HostPairs CollectPairs(IcpTerm& term, const Eigen::Isometry3d& T, const IcpTermOptions& t) {
  const Correspondences c = term.LastCorrespondences();
  const PointCloud& source = term.source();
  const PointCloud& target = term.target().target();
  HostPairs pairs;
  for (size_t i = 0; i < c.target_index.size(); ++i) {
    const int32_t j = c.target_index[i];
    if (j < 0) continue;
    const Eigen::Vector3d q = T * source.points[i].cast<double>();
    const Eigen::Vector3d s = target.points[size_t(j)].cast<double>();
    pairs.a.push_back(q);
    pairs.b.push_back(s);
    if (target.has_normals()) pairs.normals.push_back(target.normals[size_t(j)].cast<double>());
    double e2 = (q - s).squaredNorm();
    if (t.metric == IcpMetric::kPointToPlane && target.has_normals()) {
      const double r = pairs.normals.back().dot(q - s);
      e2 = r * r;
    }
    pairs.weights.push_back(IcpLossWeight(t.loss, t.loss_scale, float(e2)));
  }
  return pairs;
}

// Ceres on the pairs held fixed (one level, the pairs' normal equations per pose). Ceres starts
// at the pose the pairs were searched from, whose normal equations the search's evaluation
// already holds: that one is not reduced again (Ceres' pose parameters give the pose back within
// rounding, hence the 1e-12 tolerance).
class FixedPairsProblem final : public DenseAlignmentProblem {
 public:
  FixedPairsProblem(IcpTerm& term, const Eigen::Isometry3d& T_searched,
                    const NormalEquations& at_searched)
      : term_(term), T_searched_(T_searched), at_searched_(at_searched) {}
  int levels() const override { return 1; }
  NormalEquations Evaluate(int, const Eigen::Isometry3d& T) override {
    if ((T.matrix() - T_searched_.matrix()).cwiseAbs().maxCoeff() < 1e-12) return at_searched_;
    return term_.EvaluateWithLastPairs(T).equations;
  }

 private:
  IcpTerm& term_;
  const Eigen::Isometry3d& T_searched_;
  const NormalEquations& at_searched_;
};

struct Update {
  Eigen::Isometry3d T;
  Eigen::Matrix4d affine;
  bool ok = true;
  std::string why;
};

Update ComputeUpdate(IcpTerm& term, const Eigen::Isometry3d& T, const NormalEquations& at_T,
                     const IcpTermOptions& t, const RegistrationOptions& o) {
  Update u{T, T.matrix(), true, ""};
  if (o.method == RegistrationMethod::kPointToPoint || o.method == RegistrationMethod::kAffine) {
    const HostPairs pairs = CollectPairs(term, T, t);
    if (o.method == RegistrationMethod::kPointToPoint) {
      const RigidFit fit = FitRigidPointToPoint(pairs.a, pairs.b, &pairs.weights);
      if (fit.degenerate) return {T, T.matrix(), false, "degenerate point-to-point pairs"};
      u.T = fit.T * T;
      u.affine = u.T.matrix();
    } else {
      const AffineFit fit = FitAffinePointToPlane(pairs.a, pairs.b, pairs.normals, &pairs.weights);
      if (fit.degenerate) {
        return {T, T.matrix(), false,
                "affine point-to-plane system has rank " + std::to_string(fit.rank) + " < 12"};
      }
      u.T = fit.T_rigid * T;
      Eigen::Matrix4d step = Eigen::Matrix4d::Identity();
      step.topLeftCorner<3, 3>() = fit.A;
      step.topRightCorner<3, 1>() = fit.t;
      u.affine = step * T.matrix();
    }
    return u;
  }
  FixedPairsProblem problem(term, T, at_T);
  const DenseSolverOptions solver = internal::IcpStepSolverOptions(o.ceres_iterations);
  const DenseSolveResult r = SolveDenseAlignment(problem, T, solver);
  if (r.failed) return {T, T.matrix(), false, r.message};
  u.T = r.T_current_reference;
  u.affine = u.T.matrix();
  return u;
}

}  // namespace

const char* RegistrationMethodName(RegistrationMethod method) {
  switch (method) {
    case RegistrationMethod::kPointToPoint: return "p2p";
    case RegistrationMethod::kPointToPlane: return "p2l";
    case RegistrationMethod::kGicp: return "gicp";
    case RegistrationMethod::kAffine: return "affine";
  }
  return "?";
}

RegistrationMethod ParseRegistrationMethod(const std::string& text) {
  for (RegistrationMethod m : {RegistrationMethod::kPointToPoint, RegistrationMethod::kPointToPlane,
                               RegistrationMethod::kGicp, RegistrationMethod::kAffine}) {
    if (text == RegistrationMethodName(m)) return m;
  }
  ThrowInvalidArgument("unknown registration method '" + text + "' (expected p2p, p2l, gicp or affine)");
}

RegistrationResult Register(Context& context, const PointCloud& source, const PointCloud& target,
                            const Eigen::Isometry3d& T_initial, const RegistrationOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  internal::CheckRegistrationOptions(o);
  PointCloudRequirements req;
  req.min_points = 3;
  CheckPointCloud(source, "source cloud", req);
  CheckPointCloud(target, "target cloud", req);
  internal::CheckRigidPose(T_initial);

  RegistrationResult result;
  Eigen::Isometry3d T = T_initial;
  Eigen::Matrix4d affine = T.matrix();
  for (size_t level = 0; level < o.scales.size(); ++level) {
    const RegistrationScale& scale = o.scales[level];
    ScaleData data = PrepareScale(context, source, target, scale, o);
    RegistrationScaleReport report;
    report.source_points = data.source.size();
    report.target_points = data.target.size();
    if (data.source.size() < 3 || data.target.size() < 3) {
      internal::SkipScale(report, "fewer than 3 points after downsampling", &result);
      continue;
    }
    // A nearest search that walks the tree (kernels/search/point_tree_backends.h) never builds the grid's
    // cells, so their size does not matter there.
    std::shared_ptr<const PointGrid> grid =
        o.correspondence == CorrespondenceMode::kNearest && NearestSearchWalksTree(context)
            ? std::make_shared<PointGrid>(context, data.target,
                                          PointGridOptions{scale.max_distance_m})
            : SearchGrid(context, data.target, scale.max_distance_m);
    IcpTerm term(context, data.source, grid, std::move(data.source_covariances),
                 std::move(data.target_covariances));
    const IcpTermOptions t = TermOptions(o, scale);
    IcpEvaluation eval;
    const auto evaluate = [&](const Eigen::Isometry3d& pose) {
      eval = term.Evaluate(pose, t);
      return internal::LoopEvaluation{eval.equations.count, eval.fitness, eval.inlier_rmse};
    };
    const auto update = [&](const Eigen::Isometry3d& pose) {
      const Update u = ComputeUpdate(term, pose, eval.equations, t, o);
      return internal::LoopUpdate{u.T, u.affine, u.ok ? std::string() : u.why};
    };
    internal::RunScaleIterations(scale, o, evaluate, update, &T, &affine, report, &result);
    result.information = eval.equations.H;
  }
  result.T_target_source = T;
  result.affine = affine;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace vkslam
