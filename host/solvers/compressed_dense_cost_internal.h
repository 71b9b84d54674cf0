// A dense term as a 7-residual Ceres cost over one pose (DESIGN.md, "Ceres on the host").
//
// Internal to the host layer (not installed): it includes Ceres.
//
// The term's normal equations at pose T (kernels/core/normal_equations.h: H = sum w J^T J,
// g = sum w J^T r, c = sum w r^2, J in the left-perturbation tangent coordinates of
// Se3Manifold) are compressed into
//   e = [ L^-1 g ; sqrt(max(0, c - |L^-1 g|^2)) ],   d e / d delta = [ L^T ; 0 ],   H = L L^T.
// Then Ceres' cost 0.5 |e|^2 equals 0.5 c, its gradient [L^T; 0]^T e equals g and its
// Gauss-Newton Hessian equals H: the same quadratic model as the N residuals themselves. The
// derivative of the last residual is left out on purpose, exactly as Gauss-Newton drops the
// second-order terms of the dense residuals.
//
// Semi-definite H (a degenerate scene, float rounding in a device reduction): H is symmetrised
// and eigen-decomposed, H = V diag(lambda) V^T, and every eigenvalue is raised to at least
// kEigenvalueFloor * max(lambda_max, 0) (and an absolute 1e-200, for H = 0); L = V diag(sqrt(.)).
// The factor need not be triangular: cost, gradient and Hessian depend only on L L^T. This
// keeps the gradient exactly g and changes H by at most the floor per direction; the cost stays
// 0.5 c unless c < g^T L^-T L^-1 g (then the last residual is 0 and the cost is larger).
#pragma once

#include <functional>

#include <Eigen/Core>
#include <ceres/sized_cost_function.h>

#include "vkslam/host/solvers/se3_manifold_internal.h"
#include "vkslam/kernels/core/normal_equations.h"

namespace vkslam {
namespace internal {

constexpr int kCompressedResiduals = 7;
// Relative to the largest eigenvalue of H; far below DenseSolverOptions::min_eigenvalue_ratio,
// so the floor never hides a degeneracy that the solver should report.
constexpr double kEigenvalueFloor = 1e-12;

struct CompressedNormalEquations {
  Eigen::Matrix<double, kCompressedResiduals, 1> residuals;
  Eigen::Matrix<double, kCompressedResiduals, kPoseTangentSize> tangent_jacobian;  // [L^T; 0]
};

// False when H, g or c is not finite, or the compressed values overflow.
bool CompressNormalEquations(const NormalEquations& normal_equations,
                             CompressedNormalEquations* compressed);

// Fills the normal equations of the dense term at `pose` (7 doubles, Se3Manifold layout);
// returns false when they cannot be computed, which Ceres treats as an invalid pose.
using NormalEquationsAtPose = std::function<bool(const double* pose, NormalEquations* out)>;

// Residuals and Jacobian as above; the Jacobian is returned in ambient (7-column) coordinates,
// AmbientJacobianFromTangent([L^T; 0]), so that Ceres' product with Se3Manifold::PlusJacobian
// is [L^T; 0] again. Each Evaluate calls `normal_equations_at` once: cache there, not here.
class CompressedDenseCost final
    : public ceres::SizedCostFunction<kCompressedResiduals, kPoseAmbientSize> {
 public:
  explicit CompressedDenseCost(NormalEquationsAtPose normal_equations_at);
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  NormalEquationsAtPose normal_equations_at_;
};

}  // namespace internal
}  // namespace vkslam
