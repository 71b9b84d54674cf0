// SE(3) as a Ceres manifold, in the pose convention of kernels/core/normal_equations.h.
//
// Internal to the host layer (not installed): it includes Ceres, which public headers never do.
//
// Ambient layout, 7 doubles: x = (tx, ty, tz, qx, qy, qz, qw), translation then the unit
// quaternion in Eigen's coefficient order, so Map<const Quaterniond>(x + 3) reads it. The pose
// maps reference points into the current frame (T_current_reference).
//
// Tangent layout, 6 doubles: delta = (v, w), translation first, w a rotation vector (radians).
// Plus is the LEFT perturbation  Plus(x, delta) = exp(delta) * x  with the exact SE(3)
// exponential exp(v, w) = (R = Exp(w), t = J_l(w) v), J_l the left Jacobian of SO(3) (Barfoot,
// "State Estimation for Robotics", ch. 7). Minus(y, x) = log(y * x^-1) is its inverse.
// Every coefficient switches to its Taylor series at small angles, so delta = 0 and tiny
// rotations are exact.
//
// Minus does not flip the quaternion sign of y * x^-1: its rotation angle lies in [0, 2*pi) so
// that Plus(x, Minus(y, x)) == y holds coefficient by coefficient, as Ceres' own
// QuaternionManifold does. Towards angle 2*pi (y's quaternion near minus x's) the inverse left
// Jacobian blows up; Minus returns false where its result is not finite. Minus normalises both
// quaternions; Plus does not (it keeps unit inputs unit to rounding).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <ceres/manifold.h>

namespace vkslam {
namespace internal {

constexpr int kPoseAmbientSize = 7;
constexpr int kPoseTangentSize = 6;
using PoseParameters = Eigen::Matrix<double, kPoseAmbientSize, 1>;
// Ceres passes Jacobians row-major.
using PlusJacobianMatrix =
    Eigen::Matrix<double, kPoseAmbientSize, kPoseTangentSize, Eigen::RowMajor>;
using MinusJacobianMatrix =
    Eigen::Matrix<double, kPoseTangentSize, kPoseAmbientSize, Eigen::RowMajor>;

// The 7 parameters of a rigid transform (its rotation's quaternion, normalised).
PoseParameters PoseParametersFromIsometry(const Eigen::Isometry3d& T);
// The rigid transform of 7 parameters; the quaternion is normalised first.
Eigen::Isometry3d IsometryFromPoseParameters(const double* x);

class Se3Manifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return kPoseAmbientSize; }
  int TangentSize() const override { return kPoseTangentSize; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  // d Plus(x, delta) / d delta at delta = 0, 7x6 row-major:
  //   [ I  -[t]x ; 0  (qw I - [qv]x) / 2 ; 0  -qv^T / 2 ].
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  // d Minus(y, x) / d y at y = x, 6x7 row-major:
  //   [ I  [t]x B ; 0  B ]  with  B = 2 [ qw I + [qv]x , -qv ]  (3x4).
  // It is also the Moore-Penrose pseudo-inverse of PlusJacobian(x): a left inverse of it that
  // vanishes on (0, q), the one ambient direction orthogonal to the tangent space.
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

PlusJacobianMatrix Se3PlusJacobian(const double* x);
MinusJacobianMatrix Se3PlusJacobianPseudoInverse(const double* x);

// For a residual whose Jacobian is known in tangent coordinates, J_tangent = d r(exp(delta) T)
// / d delta at 0 (what the kernels compute), the ambient Jacobian a CostFunction must return.
// Ceres forms J_ambient * PlusJacobian(x); since pinv(P) * P = I for the full-column-rank P, that
// product is J_tangent again, exactly up to rounding.
template <int kRows>
Eigen::Matrix<double, kRows, kPoseAmbientSize, Eigen::RowMajor> AmbientJacobianFromTangent(
    const double* x, const Eigen::Matrix<double, kRows, kPoseTangentSize>& J_tangent) {
  return J_tangent * Se3PlusJacobianPseudoInverse(x);
}

}  // namespace internal
}  // namespace vkslam
