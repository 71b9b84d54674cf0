// Pose graph optimisation on Ceres: the maximum-likelihood poses of a PoseGraph given its
// measurements, from the graph's poses or a chordal initialisation (chordal_initialisation.h).
//
// Unknowns: every node's T_world_node except the gauge (PoseGraph::FixedNodeIds(), held
// constant). 3D: 7 parameters (tx ty tz qx qy qz qw) on the library's SE(3) manifold
// (host/solvers/se3_manifold_internal.h, left perturbation). 2D: (x, y, theta), theta free (not
// wrapped: the residuals are periodic in it).
//
// Residual of an edge i -> j with measurement T~ = (R~, t~), by PoseGraphWeighting:
// - kFull: the g2o error, in the measurement's frame,
//     e = [ R~^T (R_i^T (t_j - t_i) - t~) ;  rotation part of T~^-1 T_i^-1 T_j ]
//   (3D rotation part 2 vec(q) of its unit quaternion with w >= 0, ~ the rotation vector; 2D the
//   angle theta_j - theta_i - theta~ wrapped to (-pi, pi]), whitened r = L^T e with
//   Omega = L L^T (Cholesky, LLT), so |r|^2 = e^T Omega e: the cost g2o minimises.
// - kIsotropic: residuals whose squared norm is exactly the edge's SE-Sync term
//     kappa |R_j - R_i R~|_F^2 + tau |t_j - t_i - R_i t~|^2
//   (tau, kappa from sesync_objective.h), so the Ceres cost 1/2 sum |r|^2 equals
//   SeSyncObjective / 2 and the minimiser is that of SE-Sync's problem (the README's published
//   optima refer to it; kFull minimisers lie above them wherever the information is
//   anisotropic). Rather than the 9 (3D) or 4 (2D) entries of R_j - R_i R~, which give
//   Gauss-Newton a poor model far from zero residual (measured on sphere2500: 17 iterations,
//   each actual decrease 1.85 times the predicted one), the rotation term is written via the error
//   rotation E = R~^T R_i^T R_j of angle theta, |E - I|_F^2 = 8 sin^2(theta / 2):
//     3D  r = [ sqrt(2 kappa) 2 vec(q_E) (w >= 0) ; sqrt(tau) (R_i^T (t_j - t_i) - t~) ]
//     2D  r = [ sqrt(8 kappa) sin(d / 2), d = wrap(theta_j - theta_i - theta~) ;
//               sqrt(tau) (R_i^T (t_j - t_i) - t~) ]
//   (|R_i^T x| = |x|), on which sphere2500 converges in 7 iterations with ratio 1.00.
//
// Robust loss (loop_loss, on loop-closure edges only; odometry edges are trusted): Cauchy,
//   rho(s) = c^2 log(1 + s / c^2) with s = |r|^2 and c = loop_loss_scale. Chosen over Huber
//   because its influence falls to zero for gross outliers (a false loop closure several metres
//   off has weight ~ c^2 / s) where Huber keeps pulling with a constant force; and over dynamic
//   covariance scaling because it is Ceres' own loss with the same redescending shape (DCS's
//   scaling min(1, 2 Phi / (Phi + s)) is likewise a loss of s) and needs no extra code to test.
//   Like every redescending loss it needs an initial guess near the truth for the correct
//   loops: start from the odometry (kOdometry), since chordal initialisation is a plain least
//   squares that the false loops corrupt. With kFull a correct edge's |r| is chi-distributed
//   with 6 (3D) or 3 (2D) degrees of freedom, so c = 3 leaves those nearly quadratic.
//
// Linear solver: the default kSparseSchur was the faster of the two on sphere2500 (Ceres 2.1
// from Debian 12 with SuiteSparse CHOLMOD; chordal init, isotropic, function_tolerance 1e-6,
// 7 iterations, f = 1687.01; 2 shared vCPUs of an AMD EPYC at 2.1 GHz; min of 3 runs):
//   ceres::Solve, 2 threads: SPARSE_SCHUR 0.75-0.79 s, SPARSE_NORMAL_CHOLESKY 0.79-0.82 s;
//                 1 thread:  0.77 s and 0.80 s (the machine's second core was busy).
// With reading the file (0.04 s) and the chordal initialisation (0.07 s), sphere2500 takes
// 0.85-0.9 s in all. Ceres' EIGEN_SPARSE backend was slower (2.2-2.7 s, measured with the
// 9 + 3 entry residual). Nearly all the time is the sparse factorisation (~85 ms of ~100 ms per
// iteration); the Jacobians take ~10 ms.
#pragma once

#include <string>

#include "vkslam/engine/enum_names.h"
#include "vkslam/host/graph/pose_graph.h"

namespace vkslam {

enum class PoseGraphWeighting { kFull, kIsotropic };
template <>
struct EnumNames<PoseGraphWeighting> {
  static constexpr const char* kWhat = "pose graph weighting";
  static constexpr NamedValue<PoseGraphWeighting> kTable[] = {
      {PoseGraphWeighting::kFull, "full"}, {PoseGraphWeighting::kIsotropic, "isotropic"}};
};

enum class PoseGraphInit {
  kOdometry,  // the graph's poses as given (a g2o file's vertices, or its chained odometry)
  kChordal,   // ChordalInitialisation (chordal_initialisation.h)
};
template <>
struct EnumNames<PoseGraphInit> {
  static constexpr const char* kWhat = "pose graph initialisation";
  static constexpr NamedValue<PoseGraphInit> kTable[] = {{PoseGraphInit::kOdometry, "odometry"},
                                                         {PoseGraphInit::kChordal, "chordal"}};
};

enum class PoseGraphLoss { kNone, kCauchy };
template <>
struct EnumNames<PoseGraphLoss> {
  static constexpr const char* kWhat = "pose graph loop loss";
  static constexpr NamedValue<PoseGraphLoss> kTable[] = {{PoseGraphLoss::kNone, "none"},
                                                         {PoseGraphLoss::kCauchy, "cauchy"}};
};

// Ceres' sparse linear solvers for the Levenberg-Marquardt steps.
enum class PoseGraphLinearSolver {
  kSparseNormalCholesky,  // SPARSE_NORMAL_CHOLESKY (SuiteSparse CHOLMOD where Ceres has it)
  kSparseSchur,           // SPARSE_SCHUR, an independent set of poses eliminated first
};
template <>
struct EnumNames<PoseGraphLinearSolver> {
  static constexpr const char* kWhat = "pose graph linear solver";
  static constexpr NamedValue<PoseGraphLinearSolver> kTable[] = {
      {PoseGraphLinearSolver::kSparseNormalCholesky, "sparse-normal-cholesky"},
      {PoseGraphLinearSolver::kSparseSchur, "sparse-schur"}};
};

// Rejected with Error (kInvalidArgument) naming the field when outside the ranges given here.
struct PoseGraphOptimizerOptions {
  PoseGraphWeighting weighting = PoseGraphWeighting::kFull;
  PoseGraphInit init = PoseGraphInit::kChordal;
  PoseGraphLoss loop_loss = PoseGraphLoss::kNone;
  double loop_loss_scale = 3.0;  // c above, in units of |r|; finite and > 0 (used by kCauchy)
  PoseGraphLinearSolver linear_solver = PoseGraphLinearSolver::kSparseSchur;
  int max_iterations = 100;  // Levenberg-Marquardt iterations, >= 0
  // Ceres' convergence tests, each finite and >= 0 (Ceres' defaults): relative cost change,
  // max-norm of the projected gradient, relative step. 1e-6 on the cost reaches the published
  // optima of the benchmark graphs to 4 digits (pose_graph_optimizer_test.cpp).
  double function_tolerance = 1e-6;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
  int num_threads = 1;  // Ceres' threads (Jacobian evaluation, linear algebra), in [1, 256]

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

enum class PoseGraphTermination {
  kConverged,      // a tolerance was met
  kMaxIterations,  // max_iterations ran out (the poses are the last accepted step's)
  kFailed,         // Ceres failed (numerical trouble); the poses are the initial ones
};
template <>
struct EnumNames<PoseGraphTermination> {
  static constexpr const char* kWhat = "pose graph termination";
  static constexpr NamedValue<PoseGraphTermination> kTable[] = {
      {PoseGraphTermination::kConverged, "converged"},
      {PoseGraphTermination::kMaxIterations, "max iterations"},
      {PoseGraphTermination::kFailed, "failed"}};
};

struct PoseGraphOptimizationResult {
  PoseGraph graph{3};  // the input with optimised poses (edges, ids, fixed ids unchanged)
  // Ceres' cost 1/2 sum rho(|r|^2) at the initial poses (after initialisation) and at the
  // solution, for the chosen weighting and loss.
  double initial_cost = 0.0;
  double final_cost = 0.0;
  // SeSyncObjective (sesync_objective.h) of the input poses, the initial poses (after
  // initialisation) and the solution.
  double input_objective = 0.0;
  double initial_objective = 0.0;
  double final_objective = 0.0;
  int iterations = 0;  // Levenberg-Marquardt iterations Ceres ran (successful or not)
  // Wall time per stage, seconds.
  double init_time_s = 0.0;   // chordal initialisation (0 for kOdometry)
  double build_time_s = 0.0;  // building the Ceres problem
  double solve_time_s = 0.0;  // ceres::Solve
  PoseGraphTermination termination = PoseGraphTermination::kConverged;
  std::string message;  // Ceres' termination message
};

// Optimises `graph` (which must pass PoseGraph::Validate()) under `options`; Error
// (kInvalidArgument) for an invalid graph or options. Deterministic for a given num_threads
// (Ceres' evaluation order is fixed); results on 1 and several threads agree to rounding.
PoseGraphOptimizationResult OptimizePoseGraph(const PoseGraph& graph,
                                              const PoseGraphOptimizerOptions& options = {});

}  // namespace vkslam
