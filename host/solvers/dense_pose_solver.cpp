// SolveDenseAlignment: one small Ceres problem per pyramid level on the compressed dense term.
#include "vkslam/host/solvers/dense_pose_solver.h"

#include <ceres/iteration_callback.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <exception>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/host/solvers/compressed_dense_cost_internal.h"
#include "vkslam/host/solvers/se3_manifold_internal.h"
#include "vkslam/kernels/core/rigid_transform.h"

namespace vkslam {

std::string DenseSolverOptions::Validate() const {
  if (max_iterations.empty()) {
    return "DenseSolverOptions::max_iterations is empty (it needs at least level 0's count)";
  }
  FieldCheck check("DenseSolverOptions");
  for (size_t i = 0; i < max_iterations.size(); ++i) {
    if (max_iterations[i] >= 0) continue;
    const std::string field = "max_iterations[" + std::to_string(i) + "]";
    check.Rule(false, field.c_str(), std::to_string(max_iterations[i]), "must be >= 0");
  }
  return check.NonNegative("function_tolerance", function_tolerance)
      .NonNegative("gradient_tolerance", gradient_tolerance)
      .NonNegative("parameter_tolerance", parameter_tolerance)
      .Rule(min_inliers >= 0, "min_inliers", std::to_string(min_inliers), "must be >= 0")
      .InClosed("min_inlier_ratio", min_inlier_ratio, 0.0, 1.0)
      .Rule(max_translation_m > 0.0, "max_translation_m", max_translation_m,
            "must be > 0 (infinity disables the test)")
      .Rule(max_rotation_deg > 0.0, "max_rotation_deg", max_rotation_deg,
            "must be > 0 (infinity disables the test)")
      .InHalfOpenBelow("min_eigenvalue_ratio", min_eigenvalue_ratio, 0.0, 1.0)
      .problem();
}

namespace {

template <typename T>
std::string Str(const T& value) {
  std::ostringstream s;
  s << value;
  return s.str();
}

void CheckInitialPose(const Eigen::Isometry3d& T) { CheckRigidTransform(T.matrix(), "T_initial"); }

// "H", "g" or "cost" when that part of `ne` is not finite, else empty.
std::string NonFinitePart(const NormalEquations& ne) {
  if (!ne.H.allFinite()) return "H";
  if (!ne.g.allFinite()) return "g";
  if (!std::isfinite(ne.cost)) return "cost";
  return {};
}

// One level's view of the problem for Ceres. It keeps the last two evaluations: Ceres asks for
// the cost at a candidate pose and, when it accepts the step, for the Jacobian at that pose
// again, and the pose it ends at is usually one of the last two. A non-finite result or an
// exception from the problem is recorded and turns every later call into a refusal.
class LevelEvaluator {
 public:
  LevelEvaluator(DenseAlignmentProblem& problem, int level, int* evaluations)
      : problem_(problem), level_(level), evaluations_(evaluations) {}

  bool At(const double* pose, NormalEquations* out) {
    if (failed()) return false;
    const Eigen::Map<const internal::PoseParameters> x(pose);
    for (int i = 0; i < cached_; ++i) {
      if (cache_[i].pose == x) {
        *out = cache_[i].normal_equations;
        return true;
      }
    }
    ++*evaluations_;
    NormalEquations ne;
    try {
      ne = problem_.Evaluate(level_, internal::IsometryFromPoseParameters(pose));
    } catch (...) {
      exception_ = std::current_exception();
      return false;
    }
    const std::string non_finite = NonFinitePart(ne);
    if (!non_finite.empty()) {
      error_ = "DenseAlignmentProblem::Evaluate(level " + Str(level_) + ") returned a non-finite " +
               non_finite + " (evaluation " + Str(*evaluations_) + ", pose t = " +
               Str(x.head<3>().transpose()) + ", q = " + Str(x.tail<4>().transpose()) + ")";
      return false;
    }
    cache_[next_] = {x, ne};
    next_ = (next_ + 1) % int(cache_.size());
    cached_ = std::min(cached_ + 1, int(cache_.size()));
    *out = ne;
    return true;
  }

  bool failed() const { return exception_ != nullptr || !error_.empty(); }
  const std::string& error() const { return error_; }
  void RethrowIfThrown() const {
    if (exception_ != nullptr) std::rethrow_exception(exception_);
  }

 private:
  struct Entry {
    internal::PoseParameters pose;
    NormalEquations normal_equations;
  };
  DenseAlignmentProblem& problem_;
  int level_;
  int* evaluations_;
  std::array<Entry, 2> cache_;
  int cached_ = 0;
  int next_ = 0;
  std::string error_;
  std::exception_ptr exception_;
};

// Ceres keeps trying shrinking steps after a refused evaluation; once the problem has failed
// there is nothing left to learn, so stop at the end of that iteration.
class StopWhenEvaluatorFailed final : public ceres::IterationCallback {
 public:
  explicit StopWhenEvaluatorFailed(const LevelEvaluator& evaluator) : evaluator_(evaluator) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    return evaluator_.failed() ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }

 private:
  const LevelEvaluator& evaluator_;
};

ceres::Solver::Summary SolveLevel(LevelEvaluator& evaluator, int max_iterations,
                                  const DenseSolverOptions& o, internal::PoseParameters* x) {
  ceres::Problem problem;  // owns the manifold and the cost
  problem.AddParameterBlock(x->data(), internal::kPoseAmbientSize, new internal::Se3Manifold);
  problem.AddResidualBlock(
      new internal::CompressedDenseCost([&evaluator](const double* pose, NormalEquations* out) {
        return evaluator.At(pose, out);
      }),
      nullptr, x->data());

  ceres::Solver::Options options;
  options.minimizer_type = ceres::TRUST_REGION;
  options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  // 7x6: QR costs nothing here and does not square the condition number as the normal
  // equations would.
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = max_iterations;
  options.function_tolerance = o.function_tolerance;
  options.gradient_tolerance = o.gradient_tolerance;
  options.parameter_tolerance = o.parameter_tolerance;
  options.num_threads = 1;
  options.minimizer_progress_to_stdout = false;
  options.logging_type = ceres::SILENT;
  StopWhenEvaluatorFailed stop(evaluator);
  options.callbacks.push_back(&stop);

  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  return summary;
}

}  // namespace

DenseSolveResult SolveDenseAlignment(DenseAlignmentProblem& problem,
                                     const Eigen::Isometry3d& T_initial,
                                     const DenseSolverOptions& options) {
  ThrowIfInvalid(options.Validate());
  CheckInitialPose(T_initial);
  const int levels = problem.levels();
  if (levels < 1) ThrowInvalidArgument("DenseAlignmentProblem::levels() = " + Str(levels) + " must be >= 1");

  DenseSolveResult result;
  result.T_current_reference = T_initial;
  result.iterations_per_level.assign(size_t(levels), 0);
  auto fail = [&](DenseSolveFailure failure, std::string message) {
    result.failed = true;
    result.failure = failure;
    result.message = std::move(message);
    result.T_current_reference = T_initial;
    result.information.setZero();
    return result;
  };

  std::vector<LevelEvaluator> evaluators;
  evaluators.reserve(size_t(levels));  // the cost functions hold references into it
  for (int level = 0; level < levels; ++level) {
    evaluators.emplace_back(problem, level, &result.evaluations);
  }

  internal::PoseParameters x = internal::PoseParametersFromIsometry(T_initial);
  // Evaluates `level` at x, or says why not (rethrowing what the problem threw).
  const auto evaluate = [&](int level, NormalEquations* out) {
    LevelEvaluator& evaluator = evaluators[size_t(level)];
    if (evaluator.At(x.data(), out)) return true;
    evaluator.RethrowIfThrown();
    return false;
  };
  NormalEquations finest;
  std::string finest_message = "level 0 skipped (max_iterations 0)";
  for (int level = levels - 1; level >= 0; --level) {
    const size_t option_index = std::min(size_t(level), options.max_iterations.size() - 1);
    const int max_iterations = options.max_iterations[option_index];
    if (max_iterations == 0) continue;
    LevelEvaluator& evaluator = evaluators[size_t(level)];
    // Ceres' first evaluation is at x: checked here (and then cached) so that Ceres never starts
    // from invalid values, which it would log as an error.
    NormalEquations at_start;
    if (!evaluate(level, &at_start)) {
      return fail(DenseSolveFailure::kInvalidNormalEquations, evaluator.error());
    }
    // The finest level's cost where that level starts (after the coarser levels): no extra
    // full-resolution evaluation at T_initial.
    if (level == 0) result.initial_cost = at_start.cost;
    const ceres::Solver::Summary summary = SolveLevel(evaluator, max_iterations, options, &x);
    // summary.iterations starts with iteration 0, the evaluation at the start pose.
    const int iterations = std::max(int(summary.iterations.size()) - 1, 0);
    result.iterations_per_level[size_t(level)] = iterations;
    result.iterations += iterations;
    evaluator.RethrowIfThrown();
    if (evaluator.failed()) {
      return fail(DenseSolveFailure::kInvalidNormalEquations, evaluator.error());
    }
    if (summary.termination_type == ceres::FAILURE ||
        summary.termination_type == ceres::USER_FAILURE) {
      return fail(DenseSolveFailure::kInvalidNormalEquations,
                  "level " + Str(level) + ": Ceres failed: " + summary.message);
    }
    if (level == 0) finest_message = "level 0: " + summary.message;
  }

  if (!evaluate(0, &finest)) {
    return fail(DenseSolveFailure::kInvalidNormalEquations, evaluators[0].error());
  }
  result.final_cost = finest.cost;
  result.inliers = finest.count;
  result.inlier_ratio = finest.candidates > 0 ? double(finest.count) / double(finest.candidates)
                                              : 0.0;

  if (finest.count < options.min_inliers || result.inlier_ratio < options.min_inlier_ratio) {
    return fail(DenseSolveFailure::kTooFewInliers,
                "level 0 at the solution: " + Str(finest.count) + " inliers of " +
                    Str(finest.candidates) + " candidates (ratio " + Str(result.inlier_ratio) +
                    "); min_inliers = " + Str(options.min_inliers) +
                    ", min_inlier_ratio = " + Str(options.min_inlier_ratio));
  }

  const Matrix6d information = 0.5 * (finest.H + finest.H.transpose());
  const Vector6d eigenvalues = Eigen::SelfAdjointEigenSolver<Matrix6d>(information,
                                                                        Eigen::EigenvaluesOnly)
                                   .eigenvalues();
  const double smallest = eigenvalues(0);
  const double largest = eigenvalues(5);
  if (!(largest > 0.0) || smallest < options.min_eigenvalue_ratio * largest) {
    return fail(DenseSolveFailure::kDegenerate,
                "level 0 at the solution: eigenvalues of H from " + Str(smallest) + " to " +
                    Str(largest) + " (ratio " + Str(smallest / largest) +
                    "); min_eigenvalue_ratio = " + Str(options.min_eigenvalue_ratio));
  }

  const Eigen::Isometry3d T_solution = internal::IsometryFromPoseParameters(x.data());
  const Eigen::Isometry3d update = T_solution * T_initial.inverse();
  const double translation_m = update.translation().norm();
  const double rotation_deg = RotationAngleDeg(update.linear());
  if (translation_m > options.max_translation_m || rotation_deg > options.max_rotation_deg) {
    return fail(DenseSolveFailure::kDiverged,
                "update from T_initial: " + Str(translation_m) + " m, " + Str(rotation_deg) +
                    " deg; max_translation_m = " + Str(options.max_translation_m) +
                    ", max_rotation_deg = " + Str(options.max_rotation_deg));
  }

  result.T_current_reference = T_solution;
  result.information = information;
  result.message = finest_message;
  return result;
}

}  // namespace vkslam
