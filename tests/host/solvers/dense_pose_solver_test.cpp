// The host pose solver, bottom up: Se3Manifold against an independent SE(3) exponential and
// Ceres' manifold invariants; the left-perturbation Jacobian convention of the kernels through
// ceres::GradientChecker; the compressed dense term against the normal equations it compresses;
// SolveDenseAlignment on host-side point-to-point problems with known answers and failures.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iterator>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <ceres/crs_matrix.h>
#include <ceres/gradient_checker.h>
#ifndef VKSLAM_SANITIZER_BUILD
#include <ceres/manifold_test_utils.h>
#endif
#include <ceres/problem.h>
#include <ceres/sized_cost_function.h>
#include <unsupported/Eigen/MatrixFunctions>

#include "vkslam/tests/support/gradient_checker_support.h"
#include "vkslam/tests/support/test_support.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/solvers/compressed_dense_cost_internal.h"
#include "vkslam/host/solvers/dense_pose_solver.h"
#include "vkslam/host/solvers/se3_manifold_internal.h"

namespace vkslam::testing {
namespace {

using Eigen::Isometry3d;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using Tangent = Eigen::Matrix<double, internal::kPoseTangentSize, 1>;
constexpr double kPi = 3.14159265358979323846;

Matrix3d Hat(const Vector3d& a) {
  Matrix3d m;
  m << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return m;
}

Vector3d RandomUnitVector(std::mt19937& rng) {
  std::normal_distribution<double> normal;
  return Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
}

// Rotation about a random axis by `angle_rad`, translation of length `translation_m`.
Tangent RandomTangent(std::mt19937& rng, double translation_m, double angle_rad) {
  Tangent delta;
  delta << translation_m * RandomUnitVector(rng), angle_rad * RandomUnitVector(rng);
  return delta;
}

// exp of the 4x4 twist matrix [[w]x v; 0 0], independent of the manifold's closed forms.
Isometry3d MatrixExp(const Tangent& delta) {
  Eigen::Matrix4d twist = Eigen::Matrix4d::Zero();
  twist.topLeftCorner<3, 3>() = Hat(delta.tail<3>());
  twist.topRightCorner<3, 1>() = delta.head<3>();
  Isometry3d T;
  T.matrix() = twist.exp();
  return T;
}

Isometry3d RandomPose(std::mt19937& rng, double translation_m, double angle_rad) {
  return MatrixExp(RandomTangent(rng, translation_m, angle_rad));
}

// Poses compared as STYLE.md asks: angle (rad) and translation (m) of T_a^-1 T_b.
struct PoseError {
  double angle_rad;
  double translation_m;
};
PoseError Difference(const Isometry3d& a, const Isometry3d& b) {
  const ::vkslam::PoseError e = ComputePoseError(a, b);
  return {e.rotation_deg * M_PI / 180.0, e.translation_m};
}

ceres::Vector Ambient(const Isometry3d& T) { return internal::PoseParametersFromIsometry(T); }

TEST(Se3Manifold, PlusWithZeroDeltaIsTheIdentity) {
  std::mt19937 rng(1);
  const internal::Se3Manifold manifold;
  for (int trial = 0; trial < 5; ++trial) {
    const internal::PoseParameters x =
        internal::PoseParametersFromIsometry(RandomPose(rng, 2.0, 3.0));
    internal::PoseParameters y;
    const Tangent zero = Tangent::Zero();
    ASSERT_TRUE(manifold.Plus(x.data(), zero.data(), y.data()));
    EXPECT_EQ(y, x);  // exactly: exp(0) is (0, 0, 0, 1) without rounding
  }
}

TEST(Se3Manifold, PlusIsTheLeftProductWithTheMatrixExponential) {
  std::mt19937 rng(2);
  const internal::Se3Manifold manifold;
  // Large, moderate, at and around the Taylor switch (1e-4 rad), tiny and pure translation.
  const double angles[] = {3.0, 1.0, 0.3, 2e-4, 1e-4, 5e-5, 1e-7, 1e-12, 0.0};
  for (const double angle : angles) {
    const Isometry3d T = RandomPose(rng, 1.5, 2.0);
    const Tangent delta = RandomTangent(rng, 0.7, angle);
    internal::PoseParameters y;
    ASSERT_TRUE(
        manifold.Plus(internal::PoseParametersFromIsometry(T).data(), delta.data(), y.data()));
    const PoseError e =
        Difference(MatrixExp(delta) * T, internal::IsometryFromPoseParameters(y.data()));
    EXPECT_LT(e.angle_rad, 1e-13) << "angle " << angle;
    EXPECT_LT(e.translation_m, 1e-13) << "angle " << angle;
  }
}

TEST(Se3Manifold, MinusInvertsPlusAndPlusInvertsMinus) {
  std::mt19937 rng(3);
  const internal::Se3Manifold manifold;
  const double angles[] = {3.1, 1.0, 1e-3, 1e-4, 3e-5, 1e-9, 0.0};
  for (const double angle : angles) {
    const internal::PoseParameters x =
        internal::PoseParametersFromIsometry(RandomPose(rng, 1.0, 2.5));
    const Tangent delta = RandomTangent(rng, 0.5, angle);
    internal::PoseParameters y;
    Tangent back;
    ASSERT_TRUE(manifold.Plus(x.data(), delta.data(), y.data()));
    ASSERT_TRUE(manifold.Minus(y.data(), x.data(), back.data()));
    EXPECT_LT((back - delta).norm(), 1e-13 * std::max(1.0, delta.norm())) << "angle " << angle;
  }
  // Plus(x, Minus(y, x)) == y coefficient by coefficient, also when y's quaternion has the
  // other sign, i.e. y * x^-1 is a turn by more than pi in the double cover.
  for (int trial = 0; trial < 10; ++trial) {
    const internal::PoseParameters x =
        internal::PoseParametersFromIsometry(RandomPose(rng, 1.0, 3.0));
    internal::PoseParameters y = internal::PoseParametersFromIsometry(RandomPose(rng, 1.0, 3.0));
    if (trial % 2 == 1) y.tail<4>() = -y.tail<4>();
    Tangent y_minus_x;
    internal::PoseParameters again;
    ASSERT_TRUE(manifold.Minus(y.data(), x.data(), y_minus_x.data()));
    ASSERT_TRUE(manifold.Plus(x.data(), y_minus_x.data(), again.data()));
    EXPECT_LT((again - y).norm(), 1e-12) << "trial " << trial;
  }
}

TEST(Se3Manifold, JacobiansMatchCentralDifferences) {
  std::mt19937 rng(4);
  const internal::Se3Manifold manifold;
  constexpr double kStep = 1e-6;
  for (int trial = 0; trial < 5; ++trial) {
    const internal::PoseParameters x =
        internal::PoseParametersFromIsometry(RandomPose(rng, 2.0, 3.0));
    internal::PlusJacobianMatrix plus_numeric;
    for (int j = 0; j < internal::kPoseTangentSize; ++j) {
      Tangent forward = Tangent::Zero(), backward = Tangent::Zero();
      forward(j) = kStep;
      backward(j) = -kStep;
      internal::PoseParameters y_forward, y_backward;
      manifold.Plus(x.data(), forward.data(), y_forward.data());
      manifold.Plus(x.data(), backward.data(), y_backward.data());
      plus_numeric.col(j) = (y_forward - y_backward) / (2.0 * kStep);
    }
    internal::PlusJacobianMatrix plus;
    ASSERT_TRUE(manifold.PlusJacobian(x.data(), plus.data()));
    EXPECT_LT((plus - plus_numeric).norm(), 1e-9 * plus.norm()) << plus << "\n\n" << plus_numeric;

    // MinusJacobian = pinv(PlusJacobian), against the pseudo-inverse computed generically.
    internal::MinusJacobianMatrix minus;
    ASSERT_TRUE(manifold.MinusJacobian(x.data(), minus.data()));
    const Eigen::Matrix<double, 7, 6> P = plus;
    const Eigen::Matrix<double, 6, 7> pinv = (P.transpose() * P).inverse() * P.transpose();
    EXPECT_LT((minus - pinv).norm(), 1e-12 * pinv.norm()) << minus << "\n\n" << pinv;
  }
}

// Ceres' invariant macro is half of this file's compile time in the sanitizer build (24 of 53 s):
// it runs in the release build only (pure host math, which the sanitizers add little to).
#ifndef VKSLAM_SANITIZER_BUILD
TEST(Se3Manifold, SatisfiesCeresManifoldInvariants) {
  using namespace ceres;  // the matchers and the macro of manifold_test_utils.h are unqualified
  std::mt19937 rng(5);
  const internal::Se3Manifold manifold;
  constexpr double kTolerance = 1e-9;
  const double angles[] = {0.0, 1e-6, 0.5, 2.0, 3.0};
  for (const double angle : angles) {
    const Vector x = Ambient(angle == 0.0 ? Isometry3d::Identity() : RandomPose(rng, 1.0, angle));
    const Vector delta = RandomTangent(rng, 0.3, std::min(angle, 1.0));
    const Vector y = Ambient(RandomPose(rng, 1.0, 2.0));
    SCOPED_TRACE(::testing::Message() << "angle " << angle);
    EXPECT_THAT_MANIFOLD_INVARIANTS_HOLD(manifold, x, delta, y, kTolerance);
  }
}
#endif

// r = T p - q with the kernels' Jacobian d r(exp(delta) T) / d delta = [I, -[T p]x], given to
// Ceres in ambient coordinates through AmbientJacobianFromTangent, as the compressed cost does.
class PointToPointCost final : public ceres::SizedCostFunction<3, internal::kPoseAmbientSize> {
 public:
  // `right_perturbation` returns the Jacobian for T exp(delta) instead, which must be caught.
  PointToPointCost(const Vector3d& p, const Vector3d& q, bool right_perturbation = false)
      : p_(p), q_(q), right_perturbation_(right_perturbation) {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Isometry3d T = internal::IsometryFromPoseParameters(parameters[0]);
    const Vector3d p_current = T * p_;
    Eigen::Map<Vector3d> r(residuals);
    r = p_current - q_;
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      Eigen::Matrix<double, 3, internal::kPoseTangentSize> J;
      if (right_perturbation_) {
        J << T.linear(), -T.linear() * Hat(p_);
      } else {
        J << Matrix3d::Identity(), -Hat(p_current);
      }
      Eigen::Map<Eigen::Matrix<double, 3, internal::kPoseAmbientSize, Eigen::RowMajor>> J_ambient(
          jacobians[0]);
      J_ambient = internal::AmbientJacobianFromTangent<3>(parameters[0], J);
    }
    return true;
  }

 private:
  Vector3d p_, q_;
  bool right_perturbation_;
};

TEST(Se3Manifold, PointJacobianInTheKernelConventionPassesGradientChecker) {
  VKSLAM_SKIP_GRADIENT_CHECKER_UNDER_ASAN();
  std::mt19937 rng(6);
  const internal::Se3Manifold manifold;
  const std::vector<const ceres::Manifold*> manifolds = {&manifold};
  for (int trial = 0; trial < 8; ++trial) {
    const internal::PoseParameters x =
        internal::PoseParametersFromIsometry(RandomPose(rng, 2.0, 3.0));
    const Vector3d p = 2.0 * RandomUnitVector(rng), q = RandomUnitVector(rng);
    const PointToPointCost left(p, q);
    const PointToPointCost right(p, q, /*right_perturbation=*/true);
    const double* parameters[] = {x.data()};
    ceres::GradientChecker::ProbeResults left_results, right_results;
    ceres::GradientChecker(&left, &manifolds, ceres::NumericDiffOptions())
        .Probe(parameters, 1e-7, &left_results);
    ceres::GradientChecker(&right, &manifolds, ceres::NumericDiffOptions())
        .Probe(parameters, 1e-7, &right_results);
    ASSERT_TRUE(left_results.return_value) << left_results.error_log;
    ASSERT_TRUE(right_results.return_value) << right_results.error_log;
    const JacobianMismatch left_mismatch = Mismatch(left_results);
    EXPECT_LT(left_mismatch.worst_relative_entry, 1e-7) << left_results.error_log;
    EXPECT_LT(left_mismatch.relative_frobenius, 1e-9) << left_results.error_log;
    EXPECT_GT(Mismatch(right_results).relative_frobenius, 1e-3)
        << "the right-perturbation Jacobian went unnoticed";
  }
}

// Normal equations of r(delta) = r0 + J delta for random J (N x 6), delta the tangent offset of
// the evaluated pose from x0: linear in delta, so the compressed cost must reproduce it exactly.
struct LinearTerm {
  internal::PoseParameters x0;
  Eigen::MatrixXd J;
  Eigen::VectorXd r0;

  NormalEquations At(const double* pose) const {
    Tangent delta;
    internal::Se3Manifold().Minus(pose, x0.data(), delta.data());
    const Eigen::VectorXd r = r0 + J * delta;
    NormalEquations ne;
    ne.H = J.transpose() * J;
    ne.g = J.transpose() * r;
    ne.cost = r.squaredNorm();
    ne.count = ne.candidates = J.rows();
    return ne;
  }
};

LinearTerm RandomLinearTerm(std::mt19937& rng, int rank) {
  std::normal_distribution<double> normal;
  LinearTerm term;
  term.x0 = internal::PoseParametersFromIsometry(RandomPose(rng, 1.0, 1.0));
  const int n = 40;
  Eigen::MatrixXd A(n, rank), B(rank, 6);
  for (int i = 0; i < A.size(); ++i) A.data()[i] = normal(rng);
  for (int i = 0; i < B.size(); ++i) B.data()[i] = normal(rng);
  term.J = A * B;  // rank `rank`
  term.r0.resize(n);
  for (int i = 0; i < n; ++i) term.r0(i) = normal(rng);
  return term;
}

struct CeresEvaluation {
  double cost;
  Eigen::VectorXd gradient;
  Matrix6d gauss_newton_hessian;
};

CeresEvaluation EvaluateWithCeres(const LinearTerm& term, internal::PoseParameters x) {
  ceres::Problem problem;
  problem.AddParameterBlock(x.data(), internal::kPoseAmbientSize, new internal::Se3Manifold);
  const auto normal_equations_at = [&term](const double* pose, NormalEquations* out) {
    *out = term.At(pose);
    return true;
  };
  problem.AddResidualBlock(new internal::CompressedDenseCost(normal_equations_at), nullptr,
                           x.data());
  CeresEvaluation out;
  std::vector<double> gradient;
  ceres::CRSMatrix jacobian;
  EXPECT_TRUE(problem.Evaluate(ceres::Problem::EvaluateOptions(), &out.cost, nullptr, &gradient,
                               &jacobian));
  out.gradient = Eigen::Map<Eigen::VectorXd>(gradient.data(), Eigen::Index(gradient.size()));
  Eigen::Matrix<double, internal::kCompressedResiduals, internal::kPoseTangentSize> J =
      Eigen::Matrix<double, internal::kCompressedResiduals, internal::kPoseTangentSize>::Zero();
  EXPECT_EQ(jacobian.num_rows, internal::kCompressedResiduals);
  EXPECT_EQ(jacobian.num_cols,
            internal::kPoseTangentSize);  // Ceres reports it in tangent coordinates
  for (int row = 0; row < jacobian.num_rows; ++row) {
    for (int k = jacobian.rows[row]; k < jacobian.rows[row + 1]; ++k) {
      J(row, jacobian.cols[k]) = jacobian.values[k];
    }
  }
  out.gauss_newton_hessian = J.transpose() * J;
  return out;
}

TEST(CompressedDenseCost, HasTheDenseTermsCostGradientAndHessian) {
  std::mt19937 rng(7);
  // Full rank, then semi-definite H (rank 4 and 1), which the eigenvalue floor must absorb.
  for (const int rank : {6, 4, 1}) {
    for (int trial = 0; trial < 3; ++trial) {
      const LinearTerm term = RandomLinearTerm(rng, rank);
      // At x0 and at a pose away from it (where the normal equations change).
      internal::PoseParameters away;
      const Tangent step = RandomTangent(rng, 0.2, 0.3);
      internal::Se3Manifold().Plus(term.x0.data(), step.data(), away.data());
      for (const internal::PoseParameters& x : {term.x0, away}) {
        const NormalEquations ne = term.At(x.data());
        const CeresEvaluation ceres_view = EvaluateWithCeres(term, x);
        SCOPED_TRACE(::testing::Message() << "rank " << rank << " trial " << trial);
        EXPECT_NEAR(ceres_view.cost, 0.5 * ne.cost, 1e-10 * ne.cost);
        EXPECT_LT((ceres_view.gradient - ne.g).norm(), 1e-10 * ne.g.norm())
            << ceres_view.gradient.transpose() << "\n" << ne.g.transpose();
        EXPECT_LT((ceres_view.gauss_newton_hessian - ne.H).norm(), 1e-10 * ne.H.norm());
      }
    }
  }
}

TEST(CompressedDenseCost, ZeroNormalEquationsGiveZeroResiduals) {
  internal::CompressedNormalEquations compressed;
  ASSERT_TRUE(internal::CompressNormalEquations(NormalEquations{}, &compressed));
  EXPECT_EQ(compressed.residuals.norm(), 0.0);
  EXPECT_TRUE(compressed.tangent_jacobian.allFinite());
}

TEST(CompressedDenseCost, RefusesNonFiniteNormalEquations) {
  internal::CompressedNormalEquations compressed;
  NormalEquations ne;
  ne.H.setIdentity();
  ne.H(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(internal::CompressNormalEquations(ne, &compressed));
  ne.H.setIdentity();
  ne.g(3) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(internal::CompressNormalEquations(ne, &compressed));
  ne.g.setZero();
  ne.cost = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(internal::CompressNormalEquations(ne, &compressed));
}

// Host-side point-to-point alignment: per level a point set p_i (reference frame), targets q_i
// (current frame) and weights; r_i = T p_i - q_i with J_i = [I, -[T p_i]x], the kernels'
// convention. Hooks let a test tamper with what a level reports.
struct PointLevel {
  std::vector<Vector3d> p, q;
  std::vector<double> w;
  int64_t extra_candidates = 0;  // candidates = count + this
};

class PointToPointProblem final : public DenseAlignmentProblem {
 public:
  explicit PointToPointProblem(std::vector<PointLevel> levels) : levels_(std::move(levels)) {}

  int levels() const override { return int(levels_.size()); }

  NormalEquations Evaluate(int level, const Isometry3d& T) override {
    ++calls;
    poses.push_back({level, T});
    const PointLevel& points = levels_.at(size_t(level));
    NormalEquations ne;
    for (size_t i = 0; i < points.p.size(); ++i) {
      const Vector3d p_current = T * points.p[i];
      const Vector3d r = p_current - points.q[i];
      Eigen::Matrix<double, 3, 6> J;
      J << Matrix3d::Identity(), -Hat(p_current);
      ne.H += points.w[i] * J.transpose() * J;
      ne.g += points.w[i] * J.transpose() * r;
      ne.cost += points.w[i] * r.squaredNorm();
    }
    ne.count = int64_t(points.p.size());
    ne.candidates = ne.count + points.extra_candidates;
    if (tamper) tamper(level, calls, &ne);
    return ne;
  }

  std::function<void(int level, int call, NormalEquations* ne)> tamper;
  int calls = 0;
  std::vector<std::pair<int, Isometry3d>> poses;

 private:
  std::vector<PointLevel> levels_;
};

// `n` points in a 2 m box in front of the reference camera, moved by T_true; level l keeps every
// 2^l-th point and (l > 0) weights them in [0.5, 1.5], so the levels differ as a pyramid does.
std::vector<PointLevel> PointLevels(std::mt19937& rng, const Isometry3d& T_true, int n,
                                    int levels, double noise_m = 0.0) {
  std::uniform_real_distribution<double> box(-1.0, 1.0), weight(0.5, 1.5);
  std::normal_distribution<double> noise(0.0, noise_m > 0.0 ? noise_m : 1.0);
  std::vector<Vector3d> p, q;
  for (int i = 0; i < n; ++i) {
    p.emplace_back(box(rng), box(rng), 2.0 + box(rng));
    q.push_back(T_true * p.back());
    if (noise_m > 0.0) q.back() += noise_m * Vector3d(noise(rng), noise(rng), noise(rng));
  }
  std::vector<PointLevel> out;
  for (int level = 0; level < levels; ++level) {
    PointLevel& points = out.emplace_back();
    for (size_t i = 0; i < p.size(); i += size_t(1) << level) {
      points.p.push_back(p[i]);
      points.q.push_back(q[i]);
      points.w.push_back(level == 0 ? 1.0 : weight(rng));
    }
  }
  return out;
}

const Isometry3d kTrue = [] {
  Isometry3d T = Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Vector3d(1.0, -2.0, 0.5).normalized()).toRotationMatrix();
  T.translation() = Vector3d(0.2, -0.1, 0.4);
  return T;
}();

// 20 degrees about a random axis and 10 cm along a random direction from T_true.
Isometry3d StartAwayFrom(const Isometry3d& T_true, std::mt19937& rng) {
  Isometry3d offset = Isometry3d::Identity();
  offset.linear() = Eigen::AngleAxisd(20.0 * kPi / 180.0, RandomUnitVector(rng)).toRotationMatrix();
  offset.translation() = 0.1 * RandomUnitVector(rng);
  return offset * T_true;
}

// Ceres stops on parameter_tolerance or function_tolerance without taking the step that met it;
// the defaults leave up to ~1e-7 of error (and ~1e-5 with noisy points, where the relative cost
// change stalls first), so the exactness tests tighten both.
DenseSolverOptions ExactOptions() {
  DenseSolverOptions options;
  options.parameter_tolerance = 1e-12;
  options.function_tolerance = 1e-15;
  options.max_iterations = {20};
  return options;
}

TEST(DensePoseSolver, RecoversTheTruePoseFrom20DegreesAnd10Centimetres) {
  std::mt19937 rng(8);
  for (int trial = 0; trial < 4; ++trial) {
    PointToPointProblem problem(PointLevels(rng, kTrue, 1000, 3));
    const Isometry3d T_initial = StartAwayFrom(kTrue, rng);
    const DenseSolveResult result = SolveDenseAlignment(problem, T_initial, ExactOptions());
    SCOPED_TRACE(::testing::Message() << "trial " << trial << ": " << result.message);
    ASSERT_FALSE(result.failed) << EnumName(result.failure);
    const PoseError e = Difference(kTrue, result.T_current_reference);
    EXPECT_LT(e.angle_rad, 1e-9);
    EXPECT_LT(e.translation_m, 1e-9);
    EXPECT_LT(result.final_cost, 1e-15);
    // initial_cost is the finest level's cost where it starts, after the coarser levels converged.
    EXPECT_GE(result.initial_cost, result.final_cost);
    EXPECT_EQ(result.inliers, 1000);
    EXPECT_EQ(result.inlier_ratio, 1.0);
    EXPECT_EQ(result.evaluations, problem.calls);
    ASSERT_EQ(result.iterations_per_level.size(), 3u);
    EXPECT_EQ(result.iterations, result.iterations_per_level[0] + result.iterations_per_level[1] +
                                     result.iterations_per_level[2]);
    EXPECT_GT(result.iterations_per_level[2], 0);
    EXPECT_THAT(result.message, ::testing::StartsWith("level 0: "));
  }
}

TEST(DensePoseSolver, DefaultOptionsConvergeToTheirParameterTolerance) {
  std::mt19937 rng(9);
  PointToPointProblem problem(PointLevels(rng, kTrue, 1000, 4));
  const DenseSolveResult result = SolveDenseAlignment(problem, StartAwayFrom(kTrue, rng));
  ASSERT_FALSE(result.failed) << result.message;
  const PoseError e = Difference(kTrue, result.T_current_reference);
  EXPECT_LT(e.angle_rad, 1e-6);
  EXPECT_LT(e.translation_m, 1e-6);
}

TEST(DensePoseSolver, NeverEvaluatesTheSamePoseTwiceInARow) {
  std::mt19937 rng(10);
  PointToPointProblem problem(PointLevels(rng, kTrue, 500, 3));
  const DenseSolveResult result =
      SolveDenseAlignment(problem, StartAwayFrom(kTrue, rng), ExactOptions());
  ASSERT_FALSE(result.failed) << result.message;
  ASSERT_EQ(result.evaluations, problem.calls);
  // Ceres asks for every accepted pose twice (cost, then Jacobian) and the solver once more for
  // the final pose; with the cache each level costs its start and one call per iteration, plus
  // the finest level at T_initial and at most one for the final pose.
  const int levels = int(result.iterations_per_level.size());
  EXPECT_LE(problem.calls, result.iterations + levels + 2);
  for (size_t i = 1; i < problem.poses.size(); ++i) {
    const bool same = problem.poses[i].first == problem.poses[i - 1].first &&
                      problem.poses[i].second.matrix() == problem.poses[i - 1].second.matrix();
    EXPECT_FALSE(same) << "call " << i << " repeats the previous one";
  }
}

TEST(DensePoseSolver, InformationIsHAtTheSolution) {
  std::mt19937 rng(11);
  PointToPointProblem problem(PointLevels(rng, kTrue, 800, 2, /*noise_m=*/0.01));
  const DenseSolveResult result =
      SolveDenseAlignment(problem, StartAwayFrom(kTrue, rng), ExactOptions());
  ASSERT_FALSE(result.failed) << result.message;
  const NormalEquations at_solution = problem.Evaluate(0, result.T_current_reference);
  EXPECT_LT((result.information - at_solution.H).norm(), 1e-12 * at_solution.H.norm());
  EXPECT_DOUBLE_EQ(result.final_cost, at_solution.cost);
  // With noise the solution is the least-squares pose: zero gradient, near T_true.
  EXPECT_LT(at_solution.g.norm(), 1e-8 * at_solution.H.norm());
  const PoseError e = Difference(kTrue, result.T_current_reference);
  EXPECT_LT(e.angle_rad, 2e-3);
  EXPECT_LT(e.translation_m, 3e-3);
}

void ExpectFailedAtTheInitialPose(const DenseSolveResult& result, DenseSolveFailure failure,
                                  const Isometry3d& T_initial) {
  EXPECT_TRUE(result.failed);
  EXPECT_EQ(result.failure, failure)
      << EnumName(result.failure) << " instead of " << EnumName(failure) << ": " << result.message;
  EXPECT_EQ(result.T_current_reference.matrix(), T_initial.matrix());
  EXPECT_EQ(result.information, Matrix6d::Zero());
  EXPECT_FALSE(result.message.empty());
}

TEST(DensePoseSolver, ReportsTooFewInliers) {
  std::mt19937 rng(12);
  const Isometry3d T_initial = StartAwayFrom(kTrue, rng);
  {  // 100 points < min_inliers = 300
    PointToPointProblem problem(PointLevels(rng, kTrue, 100, 2));
    const DenseSolveResult result = SolveDenseAlignment(problem, T_initial);
    ExpectFailedAtTheInitialPose(result, DenseSolveFailure::kTooFewInliers, T_initial);
    EXPECT_EQ(result.inliers, 100);
  }
  {  // 1000 of 10000 candidates: ratio 0.1 < min_inlier_ratio = 0.2
    std::vector<PointLevel> levels = PointLevels(rng, kTrue, 1000, 2);
    levels[0].extra_candidates = 9000;
    PointToPointProblem problem(std::move(levels));
    const DenseSolveResult result = SolveDenseAlignment(problem, T_initial);
    ExpectFailedAtTheInitialPose(result, DenseSolveFailure::kTooFewInliers, T_initial);
    EXPECT_DOUBLE_EQ(result.inlier_ratio, 0.1);
    EXPECT_THAT(result.message, ::testing::HasSubstr("min_inlier_ratio"));
  }
}

TEST(DensePoseSolver, ReportsDivergenceAndKeepsTheInitialPose) {
  std::mt19937 rng(13);
  PointToPointProblem problem(PointLevels(rng, kTrue, 1000, 3));
  Isometry3d T_initial = kTrue;
  T_initial.translation() += Vector3d(0.6, -0.8, 0.0);  // 1 m away
  DenseSolverOptions options;
  options.max_translation_m = 0.3;
  const DenseSolveResult result = SolveDenseAlignment(problem, T_initial, options);
  ExpectFailedAtTheInitialPose(result, DenseSolveFailure::kDiverged, T_initial);
  EXPECT_THAT(result.message, ::testing::HasSubstr("max_translation_m"));
  // The solver did reach T_true; it is the 1 m update that the test rejects.
  EXPECT_LT(result.final_cost, 1e-10);
  // The rotation bound works the same way.
  Isometry3d T_turned = kTrue;
  T_turned.linear() = Eigen::AngleAxisd(0.7, Vector3d::UnitZ()) * kTrue.linear();  // 40 deg
  T_turned.translation() = Eigen::AngleAxisd(0.7, Vector3d::UnitZ()) * kTrue.translation();
  const DenseSolveResult turned = SolveDenseAlignment(problem, T_turned, options);
  ExpectFailedAtTheInitialPose(turned, DenseSolveFailure::kDiverged, T_turned);
  EXPECT_THAT(turned.message, ::testing::HasSubstr("max_rotation_deg"));
}

TEST(DensePoseSolver, ReportsDegenerateGeometry) {
  std::mt19937 rng(14);
  const Isometry3d T_initial = StartAwayFrom(kTrue, rng);
  std::vector<PointLevel> same_point(2), on_a_line(2);
  for (int i = 0; i < 600; ++i) {
    const Vector3d p(0.1, 0.2, 2.0);
    const Vector3d l = Vector3d(0.0, 0.0, 1.5) + (i / 300.0) * Vector3d(1.0, 0.5, 0.2);
    for (int level = 0; level < 2; ++level) {
      same_point[size_t(level)].p.push_back(p);
      same_point[size_t(level)].q.push_back(kTrue * p);
      same_point[size_t(level)].w.push_back(1.0);
      on_a_line[size_t(level)].p.push_back(l);
      on_a_line[size_t(level)].q.push_back(kTrue * l);
      on_a_line[size_t(level)].w.push_back(1.0);
    }
  }
  for (std::vector<PointLevel>* levels : {&same_point, &on_a_line}) {
    PointToPointProblem problem(*levels);
    const DenseSolveResult result = SolveDenseAlignment(problem, T_initial);
    ExpectFailedAtTheInitialPose(result, DenseSolveFailure::kDegenerate, T_initial);
    EXPECT_THAT(result.message, ::testing::HasSubstr("min_eigenvalue_ratio"));
  }
}

TEST(DensePoseSolver, ReportsNonFiniteNormalEquations) {
  std::mt19937 rng(15);
  const Isometry3d T_initial = StartAwayFrom(kTrue, rng);
  struct Case {
    const char* what;
    std::function<void(int level, int call, NormalEquations* ne)> tamper;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Case cases[] = {
      {"non-finite H", [&](int level, int, NormalEquations* ne) {
         if (level == 0) ne->H(2, 4) = nan;  // at T_initial, before any Ceres iteration
       }},
      {"non-finite g", [&](int level, int call, NormalEquations* ne) {
         if (level == 2 && call >= 4) ne->g(1) = std::numeric_limits<double>::infinity();
       }},
      {"non-finite cost", [&](int level, int call, NormalEquations* ne) {
         if (level == 0 && call > 1) ne->cost = nan;  // on the finest level's solve
       }},
  };
  for (const Case& c : cases) {
    PointToPointProblem problem(PointLevels(rng, kTrue, 1000, 3));
    problem.tamper = c.tamper;
    const DenseSolveResult result = SolveDenseAlignment(problem, T_initial);
    SCOPED_TRACE(c.what);
    ExpectFailedAtTheInitialPose(result, DenseSolveFailure::kInvalidNormalEquations, T_initial);
    EXPECT_THAT(result.message, ::testing::HasSubstr(c.what));
    // The solve stops at once instead of retrying shrinking steps.
    EXPECT_EQ(problem.calls, result.evaluations);
  }
}

TEST(DensePoseSolver, PropagatesErrorsFromTheProblem) {
  std::mt19937 rng(16);
  PointToPointProblem problem(PointLevels(rng, kTrue, 1000, 3));
  problem.tamper = [](int level, int call, NormalEquations*) {
    if (level == 1 && call > 3) throw Error(Error::Category::kDevice, "device lost (test)");
  };
  ExpectError([&] { SolveDenseAlignment(problem, StartAwayFrom(kTrue, rng)); },
              Error::Category::kDevice, "device lost (test)");
}

TEST(DensePoseSolver, RejectsBadOptionsAndPoses) {
  std::mt19937 rng(17);
  PointToPointProblem problem(PointLevels(rng, kTrue, 500, 2));
  const auto expect_rejected = [&](const DenseSolverOptions& options, const char* field) {
    ExpectError([&] { SolveDenseAlignment(problem, Isometry3d::Identity(), options); },
                Error::Category::kInvalidArgument, field);
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  DenseSolverOptions o;
  o.max_iterations = {};
  expect_rejected(o, "max_iterations is empty");
  o = {};
  o.max_iterations = {5, -1};
  expect_rejected(o, "max_iterations[1] = -1");
  o = {};
  o.function_tolerance = -1.0;
  expect_rejected(o, "function_tolerance");
  o = {};
  o.gradient_tolerance = nan;
  expect_rejected(o, "gradient_tolerance");
  o = {};
  o.parameter_tolerance = std::numeric_limits<double>::infinity();
  expect_rejected(o, "parameter_tolerance");
  o = {};
  o.min_inliers = -5;
  expect_rejected(o, "min_inliers");
  o = {};
  o.min_inlier_ratio = 1.5;
  expect_rejected(o, "min_inlier_ratio");
  o = {};
  o.max_translation_m = 0.0;
  expect_rejected(o, "max_translation_m");
  o = {};
  o.max_rotation_deg = nan;
  expect_rejected(o, "max_rotation_deg");
  o = {};
  o.min_eigenvalue_ratio = 1.0;
  expect_rejected(o, "min_eigenvalue_ratio");
  EXPECT_EQ(problem.calls, 0);

  const auto expect_pose_rejected = [&](const Isometry3d& T, const char* fragment) {
    ExpectError([&] { SolveDenseAlignment(problem, T); }, Error::Category::kInvalidArgument,
                fragment);
  };
  Isometry3d scaled = kTrue;
  scaled.linear() *= 1.00001;
  expect_pose_rejected(scaled, "T_initial is not a rigid transform: max |R^T R - I|");
  Isometry3d reflected = kTrue;
  reflected.linear().col(2) *= -1.0;
  expect_pose_rejected(reflected, "det R");
  Isometry3d not_finite = kTrue;
  not_finite.translation().x() = nan;
  expect_pose_rejected(not_finite, "T_initial is not a rigid transform: not finite");
  Isometry3d projective = kTrue;
  projective.matrix()(3, 0) = 0.1;
  expect_pose_rejected(projective, "last row");
  // Within the 1e-6 tolerance a rotation is accepted.
  Isometry3d nearly = kTrue;
  nearly.linear() *= 1.0 + 1e-8;
  EXPECT_NO_THROW(SolveDenseAlignment(problem, nearly));

  PointToPointProblem no_levels(std::vector<PointLevel>{});
  ExpectError([&] { SolveDenseAlignment(no_levels, Isometry3d::Identity()); },
              Error::Category::kInvalidArgument, "levels() = 0");
}

TEST(DensePoseSolver, FailureNamesAreDistinct) {
  const DenseSolveFailure all[] = {
      DenseSolveFailure::kNone,          DenseSolveFailure::kTooFewInliers,
      DenseSolveFailure::kDiverged,      DenseSolveFailure::kDegenerate,
      DenseSolveFailure::kNoConvergence, DenseSolveFailure::kInvalidNormalEquations};
  std::set<std::string> names;
  for (const DenseSolveFailure f : all) names.insert(EnumName(f));
  EXPECT_EQ(names.size(), std::size(all));
  EXPECT_EQ(names.count("unknown"), 0u);
}

}  // namespace
}  // namespace vkslam::testing
