// Solving a 6-DoF pose from dense terms whose normal equations a device reduces (DESIGN.md,
// "Ceres on the host").
//
// A DenseAlignmentProblem evaluates, for a pose T (T_current_reference) and a pyramid level,
// the normal equations of its dense term (kernels/core/normal_equations.h: left perturbation,
// translation first). SolveDenseAlignment runs Ceres (Levenberg-Marquardt, SE(3) manifold) on
// each level from the coarsest (levels() - 1) to the finest (0), starting the next level from
// the previous level's pose. The dense term enters Ceres as a compressed cost function with 7
// residuals: with H = L L^T, e = [L^-1 g ; sqrt(max(0, c - |L^-1 g|^2))] and Jacobian [L^T; 0]
// (in the local coordinates of the manifold), which has the dense term's cost, gradient and
// Gauss-Newton Hessian. Each pose Ceres evaluates costs one Evaluate() call, i.e. one device
// submit: Ceres' repeated requests at one pose (cost, then Jacobian) are served from a cache.
// A typical solve costs levels() + iterations + 1 calls.
//
// Robust weights are applied by the problem itself (iteratively reweighted per evaluation).
// On any failure the result carries T_initial, never a partly solved pose.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "vkslam/engine/enum_names.h"
#include "vkslam/kernels/core/normal_equations.h"

namespace vkslam {

class DenseAlignmentProblem {
 public:
  virtual ~DenseAlignmentProblem() = default;
  virtual int levels() const = 0;  // >= 1
  // Normal equations at `level` (0 = finest) for T_current_reference; H, g and cost must be
  // finite (see DenseSolveFailure::kInvalidNormalEquations). May throw vkslam::Error.
  virtual NormalEquations Evaluate(int level, const Eigen::Isometry3d& T_current_reference) = 0;
};

// Why a solve failed. After the last level the finest level's normal equations at the pose where
// Ceres stopped are tested for kTooFewInliers, then kDegenerate (a degenerate scene may also
// drift), then kDiverged; the first that fires is reported.
enum class DenseSolveFailure {
  kNone,
  kTooFewInliers,  // count < min_inliers or count / candidates < min_inlier_ratio at level 0
  kDiverged,       // the update from the initial pose exceeds max_translation_m / max_rotation_deg
  kDegenerate,     // H at the solution: smallest eigenvalue < min_eigenvalue_ratio * largest
  kNoConvergence,  // every level ran out of iterations without a usable pose (reserved)
  // Evaluate() returned a non-finite H, g or cost (on any level, at any pose Ceres tried), or
  // Ceres could not start from them. Reported as soon as it happens; no later test runs.
  kInvalidNormalEquations,
};
template <>
struct EnumNames<DenseSolveFailure> {
  static constexpr const char* kWhat = "dense solve failure";
  static constexpr NamedValue<DenseSolveFailure> kTable[] = {
      {DenseSolveFailure::kNone, "none"},
      {DenseSolveFailure::kTooFewInliers, "too few inliers"},
      {DenseSolveFailure::kDiverged, "diverged"},
      {DenseSolveFailure::kDegenerate, "degenerate"},
      {DenseSolveFailure::kNoConvergence, "no convergence"},
      {DenseSolveFailure::kInvalidNormalEquations, "invalid normal equations"}};
};

// Rejected with Error (kInvalidArgument) naming the field when outside the ranges given here.
struct DenseSolverOptions {
  // Ceres iterations per level, index = level (0 = finest); missing entries use the last.
  // Non-empty, each >= 0; 0 skips that level (level 0 is still evaluated for the result).
  std::vector<int> max_iterations = {10, 10, 10, 10};
  // Ceres' convergence tests, each finite and >= 0. Ceres stops on parameter_tolerance without
  // taking the step that met it, so the solution can be off by up to about
  // parameter_tolerance * |x| (x the 7 pose parameters): lower it for sub-micrometre results.
  double function_tolerance = 1e-6;   // relative cost change
  double gradient_tolerance = 1e-10;  // max-norm of the projected gradient
  double parameter_tolerance = 1e-7;  // relative step
  // Failure tests on the finest level's normal equations at the solution.
  int64_t min_inliers = 300;      // >= 0
  double min_inlier_ratio = 0.2;  // in [0, 1]
  // Each > 0 (infinity disables), on T_solution * T_initial^-1: its |t| and its rotation angle.
  double max_translation_m = 0.3;
  double max_rotation_deg = 30.0;
  // In [0, 1). H mixes units (metres, radians): the ratio is only meaningful for a scene of
  // roughly unit extent; 0 still reports an H with no positive or with negative eigenvalues.
  double min_eigenvalue_ratio = 1e-9;  // smallest / largest eigenvalue of H

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

// Costs are NormalEquations::cost, sum w r^2 as the problem reports it (Ceres' cost is half).
// When failed, only the pose and the information are reset; the other fields describe where the
// solver stopped, to say why it failed.
struct DenseSolveResult {
  Eigen::Isometry3d T_current_reference = Eigen::Isometry3d::Identity();  // T_initial if failed
  // H at the solution, finest level, symmetrised; zero if failed.
  Matrix6d information = Matrix6d::Zero();
  int iterations = 0;                     // Ceres iterations over all levels
  std::vector<int> iterations_per_level;  // index = level
  // Evaluate() calls; the repeats Ceres asks for at one pose are served from a cache.
  int evaluations = 0;
  // Finest level at the pose it starts from (after the coarser levels; no extra evaluation).
  double initial_cost = 0.0;
  double final_cost = 0.0;    // finest level, at the solution
  double inlier_ratio = 0.0;  // count / candidates, finest level, at the solution (0 if none)
  int64_t inliers = 0;        // count, finest level, at the solution
  bool failed = false;
  DenseSolveFailure failure = DenseSolveFailure::kNone;
  std::string message;  // why it failed, or Ceres' termination message on level 0
};

// Throws Error (kInvalidArgument) on bad options, problem.levels() < 1, or a T_initial that is
// not rigid (CheckRigidTransform, kernels/core/rigid_transform.h).
// An Error thrown by problem.Evaluate() propagates (after Ceres has returned). Single-threaded
// and deterministic: the same normal equations give the same result.
DenseSolveResult SolveDenseAlignment(DenseAlignmentProblem& problem,
                                     const Eigen::Isometry3d& T_initial,
                                     const DenseSolverOptions& options = {});

}  // namespace vkslam
