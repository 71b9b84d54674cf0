// The ICP loop (icp_loop.h): scales, iterations, pose updates, convergence.
#include "vkslam/host/registration/icp_loop.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "vkslam/host/solvers/closed_form_registration.h"
#include "vkslam/host/solvers/dense_pose_solver.h"
#include "vkslam/kernels/core/rigid_transform.h"

namespace vkslam {
namespace internal {
namespace {

double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// Ceres options of one ICP pose update on pairs held fixed: ceres_iterations LM steps, no
// failure tests (the ICP loop judges the pairs).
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

// Ceres on the pairs held fixed (one level, the pairs' normal equations per pose). Ceres starts
// at the pose the pairs were made at, whose normal equations the evaluation already holds: that
// one is not reduced again (Ceres' pose parameters give the pose back within rounding, hence
// the 1e-12 tolerance).
class FixedPairsProblem final : public DenseAlignmentProblem {
 public:
  FixedPairsProblem(IcpPairProvider& pairs, const Eigen::Isometry3d& T_paired,
                    const NormalEquations& at_paired)
      : pairs_(pairs), T_paired_(T_paired), at_paired_(at_paired) {}
  int levels() const override { return 1; }
  NormalEquations Evaluate(int, const Eigen::Isometry3d& T) override {
    if ((T.matrix() - T_paired_.matrix()).cwiseAbs().maxCoeff() < 1e-12) return at_paired_;
    return pairs_.EvaluateFixed(T);
  }

 private:
  IcpPairProvider& pairs_;
  const Eigen::Isometry3d& T_paired_;
  const NormalEquations& at_paired_;
};

// A pose update from the pairs of the last evaluation; `failure` empty when it worked.
struct Update {
  Eigen::Isometry3d T;
  Eigen::Matrix4d affine;
  std::string failure;
};

Update ComputeUpdate(IcpPairProvider& provider, const Eigen::Isometry3d& T,
                     const NormalEquations& at_T, const IcpTermOptions& t,
                     const RegistrationOptions& o) {
  if (o.method == RegistrationMethod::kPointToPoint || o.method == RegistrationMethod::kAffine) {
    const IcpHostPairs pairs = provider.HostPairs(T);
    // The IRLS weights of the pairs' residuals (point-to-plane where the metric and normals
    // allow, else point-to-point), as the device reduction weights them.
    std::vector<double> weights;
    weights.reserve(pairs.a.size());
    const bool plane = t.metric == IcpMetric::kPointToPlane && !pairs.normals.empty();
    for (size_t k = 0; k < pairs.a.size(); ++k) {
      double e2 = (pairs.a[k] - pairs.b[k]).squaredNorm();
      if (plane) {
        const double r = pairs.normals[k].dot(pairs.a[k] - pairs.b[k]);
        e2 = r * r;
      }
      weights.push_back(IcpLossWeight(t.loss, t.loss_scale, float(e2)));
    }
    if (o.method == RegistrationMethod::kPointToPoint) {
      const RigidFit fit = FitRigidPointToPoint(pairs.a, pairs.b, &weights);
      if (fit.degenerate) return {T, T.matrix(), "degenerate point-to-point pairs"};
      const Eigen::Isometry3d next = fit.T * T;
      return {next, next.matrix(), ""};
    }
    const AffineFit fit = FitAffinePointToPlane(pairs.a, pairs.b, pairs.normals, &weights);
    if (fit.degenerate) {
      return {T, T.matrix(),
              "affine point-to-plane system has rank " + std::to_string(fit.rank) + " < 12"};
    }
    Eigen::Matrix4d step = Eigen::Matrix4d::Identity();
    step.topLeftCorner<3, 3>() = fit.A;
    step.topRightCorner<3, 1>() = fit.t;
    return {fit.T_rigid * T, step * T.matrix(), ""};
  }
  FixedPairsProblem problem(provider, T, at_T);
  const DenseSolveResult r =
      SolveDenseAlignment(problem, T, IcpStepSolverOptions(o.ceres_iterations));
  if (r.failed) return {T, T.matrix(), r.message};
  return {r.T_current_reference, r.T_current_reference.matrix(), ""};
}

// One scale's iterations: evaluate at *T, then up to scale.max_iterations times update,
// evaluate again and test Open3D's convergence criteria; stops as failed on too few pairs
// (< 6) or a failed update. Completes `report` and the result's per-scale fields.
void RunScale(IcpPairProvider& provider, const RegistrationScale& scale,
              const RegistrationOptions& o, Eigen::Isometry3d* T, Eigen::Matrix4d* affine,
              RegistrationScaleReport report, RegistrationResult* result) {
  const IcpTermOptions t = IcpScaleTermOptions(o, scale);
  IcpEvaluation eval = provider.Evaluate(*T);
  report.reason = RegistrationTermination::kMaxIterations;
  report.termination = "max_iterations reached";
  for (int it = 0; it < scale.max_iterations; ++it) {
    if (eval.equations.count < 6) {
      report.reason = RegistrationTermination::kTooFewPairs;
      report.termination = "too few pairs (" + std::to_string(eval.equations.count) +
                           ") within " + std::to_string(scale.max_distance_m) + " m";
      break;
    }
    const Update u = ComputeUpdate(provider, *T, eval.equations, t, o);
    if (!u.failure.empty()) {
      report.reason = RegistrationTermination::kUpdateFailed;
      report.termination = "pose update failed: " + u.failure;
      break;
    }
    const Eigen::Isometry3d step = u.T * T->inverse();
    *T = u.T;
    *affine = u.affine;
    ++report.iterations;
    const IcpEvaluation next = provider.Evaluate(*T);
    const bool small_change = std::abs(next.fitness - eval.fitness) < o.relative_fitness &&
                              std::abs(next.inlier_rmse - eval.inlier_rmse) < o.relative_rmse;
    const bool small_step = step.translation().norm() < o.min_update_translation_m &&
                            RotationAngleDeg(step.linear()) < o.min_update_rotation_deg;
    eval = next;
    if (small_change || small_step) {
      report.reason = small_change ? RegistrationTermination::kSmallChange
                                   : RegistrationTermination::kSmallUpdate;
      report.termination = small_change ? "relative fitness and RMSE change below tolerance"
                                        : "update below tolerance";
      break;
    }
  }
  report.fitness = eval.fitness;
  report.inlier_rmse = eval.inlier_rmse;
  result->iterations += report.iterations;
  result->fitness = eval.fitness;
  result->inlier_rmse = eval.inlier_rmse;
  result->reason = report.reason;
  result->converged = RegistrationConverged(report.reason);
  result->failed = RegistrationFailed(report.reason);
  result->termination = report.termination;
  result->information = eval.equations.H;
  result->scales.push_back(report);
}

}  // namespace

IcpTermOptions IcpScaleTermOptions(const RegistrationOptions& o, const RegistrationScale& scale) {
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
  t.device_nearest = o.device_nearest;
  t.search.max_distance_m = scale.max_distance_m;
  t.search.max_normal_angle_deg = o.max_normal_angle_deg < 180.f ? o.max_normal_angle_deg : 30.f;
  t.search.max_intensity_difference = o.max_intensity_difference;
  t.trim_fraction = o.trim_fraction;
  t.median_factor = o.median_factor;
  t.max_normal_angle_deg = o.max_normal_angle_deg;
  return t;
}

RegistrationResult RunIcp(const RegistrationOptions& o, const Eigen::Isometry3d& T_initial,
                          const IcpScaleSetup& setup) {
  const auto start = std::chrono::steady_clock::now();
  RegistrationResult result;
  Eigen::Isometry3d T = T_initial;
  Eigen::Matrix4d affine = T.matrix();
  for (const RegistrationScale& scale : o.scales) {
    const auto scale_start = std::chrono::steady_clock::now();
    RegistrationScaleReport report;
    std::string skip;
    const std::unique_ptr<IcpPairProvider> provider = setup(scale, &report, &skip);
    if (!provider) {
      report.reason = RegistrationTermination::kScaleSkipped;
      report.termination = skip;
      report.time_ms = MsSince(scale_start);
      result.reason = report.reason;
      result.failed = true;
      result.converged = false;
      result.termination = skip;
      result.scales.push_back(report);
      continue;
    }
    RunScale(*provider, scale, o, &T, &affine, report, &result);
    result.scales.back().time_ms = MsSince(scale_start);
  }
  result.T_target_source = T;
  result.affine = affine;
  result.time_ms = MsSince(start);
  return result;
}

}  // namespace internal
}  // namespace vkslam
