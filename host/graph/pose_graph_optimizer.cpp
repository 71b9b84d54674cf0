// Pose graph optimisation on Ceres (pose_graph_optimizer.h).
#include "vkslam/host/graph/pose_graph_optimizer.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <Eigen/Cholesky>
#include <chrono>
#include <cmath>
#include <memory>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/host/graph/chordal_initialisation.h"
#include "vkslam/host/graph/sesync_objective.h"
#include "vkslam/host/solvers/se3_manifold_internal.h"

namespace vkslam {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Quat = Eigen::Quaternion<T>;

// 3D, kFull: r = L^T [ R~^T (R_i^T (t_j - t_i) - t~) ; 2 vec(q~^* q_i^* q_j) (w >= 0) ].
struct Se3FullResidual {
  Se3FullResidual(const Eigen::Isometry3d& T_from_to, const Eigen::MatrixXd& information)
      : q_to_from(Eigen::Quaterniond(T_from_to.linear()).conjugate()),
        t_from_to(T_from_to.translation()),
        sqrt_information(Eigen::Matrix<double, 6, 6>(information).llt().matrixU()) {}

  template <typename T>
  bool operator()(const T* x_i, const T* x_j, T* residual) const {
    const Eigen::Map<const Vec3<T>> t_i(x_i), t_j(x_j);
    const Eigen::Map<const Quat<T>> q_i(x_i + 3), q_j(x_j + 3);
    const Quat<T> q_i_inverse = q_i.conjugate();
    const Quat<T> q_meas_inverse = q_to_from.cast<T>();
    Eigen::Matrix<T, 6, 1> e;
    e.template head<3>() = q_meas_inverse * (q_i_inverse * (t_j - t_i) - t_from_to.cast<T>());
    const Quat<T> q_error = q_meas_inverse * (q_i_inverse * q_j);
    e.template tail<3>() = (q_error.w() < T(0) ? T(-2) : T(2)) * q_error.vec();
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residual);
    r = sqrt_information.cast<T>() * e;
    return true;
  }

  Eigen::Quaterniond q_to_from;
  Eigen::Vector3d t_from_to;
  Eigen::Matrix<double, 6, 6> sqrt_information;  // L^T, upper triangular
};

// 3D, kIsotropic: the SE-Sync terms written as residuals whose Gauss-Newton model is nearly
// exact (pose_graph_optimizer.h): with E = R~^T R_i^T R_j of angle theta and unit quaternion q_E
// (w >= 0), |R_j - R_i R~|_F^2 = |E - I|_F^2 = 8 sin^2(theta / 2) = 2 |2 vec(q_E)|^2, and
// |t_j - t_i - R_i t~| = |R_i^T (t_j - t_i) - t~|. So
//   r = [ sqrt(2 kappa) 2 vec(q_E) ; sqrt(tau) (R_i^T (t_j - t_i) - t~) ]
// has |r|^2 equal to the edge's term of SeSyncObjective exactly.
struct Se3IsotropicResidual {
  Se3IsotropicResidual(const Eigen::Isometry3d& T_from_to, const SeSyncWeights& w)
      : q_to_from(Eigen::Quaterniond(T_from_to.linear()).conjugate()),
        t_from_to(T_from_to.translation()),
        rotation_scale(2.0 * std::sqrt(2.0 * w.kappa)),
        sqrt_tau(std::sqrt(w.tau)) {}

  template <typename T>
  bool operator()(const T* x_i, const T* x_j, T* residual) const {
    const Eigen::Map<const Vec3<T>> t_i(x_i), t_j(x_j);
    const Eigen::Map<const Quat<T>> q_i(x_i + 3), q_j(x_j + 3);
    const Quat<T> q_i_inverse = q_i.conjugate();
    const Quat<T> q_error = q_to_from.cast<T>() * (q_i_inverse * q_j);
    const T s = q_error.w() < T(0) ? T(-rotation_scale) : T(rotation_scale);
    const Vec3<T> dt = q_i_inverse * (t_j - t_i) - t_from_to.cast<T>();
    for (int k = 0; k < 3; ++k) {
      residual[k] = s * q_error.vec()(k);
      residual[3 + k] = T(sqrt_tau) * dt(k);
    }
    return true;
  }

  Eigen::Quaterniond q_to_from;
  Eigen::Vector3d t_from_to;
  double rotation_scale, sqrt_tau;
};

template <typename T>
Eigen::Matrix<T, 2, 2> Rotation2(const T& theta) {
  using std::cos;
  using std::sin;
  const T c = cos(theta), s = sin(theta);
  Eigen::Matrix<T, 2, 2> R;
  R << c, -s, s, c;
  return R;
}

// 2D, kFull: r = L^T [ R~^T (R_i^T (t_j - t_i) - t~) ; wrap(theta_j - theta_i - theta~) ].
struct Se2FullResidual {
  Se2FullResidual(const Eigen::Isometry3d& T_from_to, const Eigen::MatrixXd& information)
      : t_from_to(T_from_to.translation().head<2>()),
        theta_from_to(Yaw(T_from_to)),
        sqrt_information(Eigen::Matrix3d(information).llt().matrixU()) {}

  template <typename T>
  bool operator()(const T* x_i, const T* x_j, T* residual) const {
    using std::atan2;
    using std::cos;
    using std::sin;
    const Eigen::Matrix<T, 2, 1> t_i(x_i[0], x_i[1]), t_j(x_j[0], x_j[1]);
    const Eigen::Matrix<T, 2, 1> t_ij = Rotation2(x_i[2]).transpose() * (t_j - t_i);
    Eigen::Matrix<T, 3, 1> e;
    e.template head<2>() = Rotation2(T(theta_from_to)).transpose() * (t_ij - t_from_to.cast<T>());
    const T angle = x_j[2] - x_i[2] - T(theta_from_to);
    e(2) = atan2(sin(angle), cos(angle));
    Eigen::Map<Eigen::Matrix<T, 3, 1>> r(residual);
    r = sqrt_information.cast<T>() * e;
    return true;
  }

  Eigen::Vector2d t_from_to;
  double theta_from_to;
  Eigen::Matrix3d sqrt_information;
};

// 2D, kIsotropic: as in 3D, with d = wrap(theta_j - theta_i - theta~) in (-pi, pi]:
// |R_j - R_i R~|_F^2 (2x2) = 4 (1 - cos d) = 8 sin^2(d / 2), so
//   r = [ sqrt(8 kappa) sin(d / 2) ; sqrt(tau) (R_i^T (t_j - t_i) - t~) ].
struct Se2IsotropicResidual {
  Se2IsotropicResidual(const Eigen::Isometry3d& T_from_to, const SeSyncWeights& w)
      : t_from_to(T_from_to.translation().head<2>()),
        theta_from_to(Yaw(T_from_to)),
        rotation_scale(std::sqrt(8.0 * w.kappa)),
        sqrt_tau(std::sqrt(w.tau)) {}

  template <typename T>
  bool operator()(const T* x_i, const T* x_j, T* residual) const {
    using std::atan2;
    using std::cos;
    using std::sin;
    const T angle = x_j[2] - x_i[2] - T(theta_from_to);
    residual[0] = T(rotation_scale) * sin(T(0.5) * atan2(sin(angle), cos(angle)));
    const Eigen::Matrix<T, 2, 1> dt =
        Rotation2(x_i[2]).transpose() * Eigen::Matrix<T, 2, 1>(x_j[0] - x_i[0], x_j[1] - x_i[1]) -
        t_from_to.cast<T>();
    residual[1] = T(sqrt_tau) * dt(0);
    residual[2] = T(sqrt_tau) * dt(1);
    return true;
  }

  Eigen::Vector2d t_from_to;
  double theta_from_to;
  double rotation_scale, sqrt_tau;
};

ceres::CostFunction* MakeCost(const PoseGraphEdge& edge, int dimension,
                              PoseGraphWeighting weighting) {
  if (dimension == 3) {
    if (weighting == PoseGraphWeighting::kFull) {
      return new ceres::AutoDiffCostFunction<Se3FullResidual, 6, 7, 7>(
          new Se3FullResidual(edge.T_from_to, edge.information));
    }
    return new ceres::AutoDiffCostFunction<Se3IsotropicResidual, 6, 7, 7>(
        new Se3IsotropicResidual(edge.T_from_to, SeSyncEdgeWeights(edge.information, 3)));
  }
  if (weighting == PoseGraphWeighting::kFull) {
    return new ceres::AutoDiffCostFunction<Se2FullResidual, 3, 3, 3>(
        new Se2FullResidual(edge.T_from_to, edge.information));
  }
  return new ceres::AutoDiffCostFunction<Se2IsotropicResidual, 3, 3, 3>(
      new Se2IsotropicResidual(edge.T_from_to, SeSyncEdgeWeights(edge.information, 2)));
}

}  // namespace

std::string PoseGraphOptimizerOptions::Validate() const {
  return FieldCheck("PoseGraphOptimizerOptions")
      .NamedValue("weighting", weighting, "pose graph weighting")
      .NamedValue("init", init, "pose graph initialisation")
      .NamedValue("loop_loss", loop_loss, "pose graph loop loss")
      .Positive("loop_loss_scale", loop_loss_scale)
      .NamedValue("linear_solver", linear_solver, "pose graph linear solver")
      .Rule(max_iterations >= 0, "max_iterations", std::to_string(max_iterations), "must be >= 0")
      .NonNegative("function_tolerance", function_tolerance)
      .NonNegative("gradient_tolerance", gradient_tolerance)
      .NonNegative("parameter_tolerance", parameter_tolerance)
      .InRange("num_threads", num_threads, 1, 256)
      .problem();
}

PoseGraphOptimizationResult OptimizePoseGraph(const PoseGraph& graph,
                                              const PoseGraphOptimizerOptions& options) {
  ThrowIfInvalid(options.Validate());
  graph.Validate();
  PoseGraphOptimizationResult result;
  result.input_objective = SeSyncObjective(graph);

  Clock::time_point start = Clock::now();
  result.graph = options.init == PoseGraphInit::kChordal ? ChordalInitialisation(graph) : graph;
  result.init_time_s = options.init == PoseGraphInit::kChordal ? Seconds(start) : 0.0;
  result.initial_objective = options.init == PoseGraphInit::kChordal ? SeSyncObjective(result.graph)
                                                                     : result.input_objective;

  start = Clock::now();
  const int d = graph.dimension();
  const int block = d == 3 ? internal::kPoseAmbientSize : 3;
  const size_t n = graph.nodes().size();
  std::vector<double> x(n * size_t(block));
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Isometry3d& T = result.graph.nodes()[i].T_world_node;
    double* xi = x.data() + i * size_t(block);
    if (d == 3) {
      Eigen::Map<internal::PoseParameters> pose(xi);
      pose = internal::PoseParametersFromIsometry(T);
    } else {
      xi[0] = T.translation().x();
      xi[1] = T.translation().y();
      xi[2] = Yaw(T);
    }
  }
  const std::vector<double> x_initial = x;

  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  internal::Se3Manifold manifold;
  ceres::CauchyLoss cauchy(options.loop_loss_scale);
  for (const PoseGraphEdge& edge : graph.edges()) {
    ceres::LossFunction* loss =
        options.loop_loss == PoseGraphLoss::kCauchy && edge.kind() == PoseGraphEdgeKind::kLoop
            ? &cauchy
            : nullptr;
    problem.AddResidualBlock(MakeCost(edge, d, options.weighting), loss,
                             x.data() + size_t(graph.NodeIndex(edge.from_id)) * size_t(block),
                             x.data() + size_t(graph.NodeIndex(edge.to_id)) * size_t(block));
  }
  if (d == 3) {
    for (size_t i = 0; i < n; ++i) problem.SetManifold(x.data() + i * size_t(block), &manifold);
  }
  std::vector<char> held(n, 0);
  for (int id : graph.FixedNodeIds()) {
    held[size_t(graph.NodeIndex(id))] = 1;
    problem.SetParameterBlockConstant(x.data() + size_t(graph.NodeIndex(id)) * size_t(block));
  }
  result.build_time_s = Seconds(start);

  ceres::Solver::Options solver_options;
  solver_options.minimizer_type = ceres::TRUST_REGION;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options.linear_solver_type = options.linear_solver == PoseGraphLinearSolver::kSparseSchur
                                          ? ceres::SPARSE_SCHUR
                                          : ceres::SPARSE_NORMAL_CHOLESKY;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  solver_options.num_threads = options.num_threads;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  start = Clock::now();
  ceres::Solve(solver_options, &problem, &summary);
  result.solve_time_s = Seconds(start);

  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  result.iterations = int(summary.iterations.size()) > 0 ? int(summary.iterations.size()) - 1 : 0;
  result.message = summary.message;
  if (summary.termination_type == ceres::CONVERGENCE ||
      summary.termination_type == ceres::USER_SUCCESS) {
    result.termination = PoseGraphTermination::kConverged;
  } else if (summary.termination_type == ceres::NO_CONVERGENCE) {
    result.termination = PoseGraphTermination::kMaxIterations;
  } else {
    result.termination = PoseGraphTermination::kFailed;
    x = x_initial;
    result.final_cost = result.initial_cost;
  }
  for (size_t i = 0; i < n; ++i) {
    if (held[i]) continue;  // bit for bit as given, not through the parameters
    const double* xi = x.data() + i * size_t(block);
    result.graph.SetPose(i, d == 3 ? internal::IsometryFromPoseParameters(xi)
                                   : Planar(xi[0], xi[1], std::remainder(xi[2], 2.0 * M_PI)));
  }
  result.final_objective = SeSyncObjective(result.graph);
  return result;
}

}  // namespace vkslam
