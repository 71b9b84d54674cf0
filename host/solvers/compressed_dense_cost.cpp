// The compressed dense term: normal equations -> 7 residuals and their Jacobian.
#include "vkslam/host/solvers/compressed_dense_cost_internal.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/Eigenvalues>

namespace vkslam {
namespace internal {
namespace {

// For H = 0 (no residual entered): keeps 1 / sqrt(floor) finite; g is then 0 as well.
constexpr double kAbsoluteEigenvalueFloor = 1e-200;

}  // namespace

bool CompressNormalEquations(const NormalEquations& normal_equations,
                             CompressedNormalEquations* compressed) {
  const Matrix6d& H = normal_equations.H;
  const Vector6d& g = normal_equations.g;
  if (!H.allFinite() || !g.allFinite() || !std::isfinite(normal_equations.cost)) return false;

  const Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(0.5 * (H + H.transpose()));
  const double floor = std::max(kEigenvalueFloor * std::max(eigen.eigenvalues().maxCoeff(), 0.0),
                                kAbsoluteEigenvalueFloor);
  const Vector6d sqrt_lambda = eigen.eigenvalues().cwiseMax(floor).cwiseSqrt();
  // L = V diag(sqrt_lambda): L^-1 g = diag(1 / sqrt_lambda) V^T g and L^T = diag(sqrt_lambda) V^T.
  const Vector6d whitened_gradient =
      (eigen.eigenvectors().transpose() * g).cwiseQuotient(sqrt_lambda);
  const double remaining = normal_equations.cost - whitened_gradient.squaredNorm();

  compressed->residuals.head<6>() = whitened_gradient;
  compressed->residuals(6) = std::sqrt(std::max(remaining, 0.0));
  compressed->tangent_jacobian.topRows<6>() =
      sqrt_lambda.asDiagonal() * eigen.eigenvectors().transpose();
  compressed->tangent_jacobian.row(6).setZero();
  return compressed->residuals.allFinite() && compressed->tangent_jacobian.allFinite();
}

CompressedDenseCost::CompressedDenseCost(NormalEquationsAtPose normal_equations_at)
    : normal_equations_at_(std::move(normal_equations_at)) {}

bool CompressedDenseCost::Evaluate(double const* const* parameters, double* residuals,
                                   double** jacobians) const {
  const double* pose = parameters[0];
  NormalEquations normal_equations;
  if (!normal_equations_at_(pose, &normal_equations)) return false;
  CompressedNormalEquations compressed;
  if (!CompressNormalEquations(normal_equations, &compressed)) return false;

  Eigen::Map<Eigen::Matrix<double, kCompressedResiduals, 1>> residual_out(residuals);
  residual_out = compressed.residuals;
  if (jacobians != nullptr && jacobians[0] != nullptr) {
    using AmbientJacobian =
        Eigen::Matrix<double, kCompressedResiduals, kPoseAmbientSize, Eigen::RowMajor>;
    Eigen::Map<AmbientJacobian> jacobian_out(jacobians[0]);
    jacobian_out =
        AmbientJacobianFromTangent<kCompressedResiduals>(pose, compressed.tangent_jacobian);
  }
  return true;
}

}  // namespace internal
}  // namespace vkslam
