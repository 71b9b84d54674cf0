// SE(3) exponential and logarithm in quaternion form, and the Jacobians of Se3Manifold.
#include "vkslam/host/solvers/se3_manifold_internal.h"

#include <cmath>

namespace vkslam {
namespace internal {
namespace {

using Eigen::Map;
using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;

// Below this angle (radians) the coefficients use their Taylor series: the closed forms lose
// digits to cancellation or divide by zero there, while the first dropped term of each series
// is below 1e-16 relative.
constexpr double kSmallAngle = 1e-4;

Matrix3d Hat(const Vector3d& a) {
  Matrix3d m;
  m << 0.0, -a.z(), a.y(),  //
      a.z(), 0.0, -a.x(),   //
      -a.y(), a.x(), 0.0;
  return m;
}

// sin(theta / 2) / theta, the factor of the quaternion's vector part in Exp(w).
double HalfSinc(double theta) {
  return theta < kSmallAngle ? 0.5 - theta * theta / 48.0 : std::sin(0.5 * theta) / theta;
}

Quaterniond QuaternionExp(const Vector3d& w) {
  const double theta = w.norm();
  Quaterniond q;
  q.w() = std::cos(0.5 * theta);
  q.vec() = HalfSinc(theta) * w;
  return q;
}

// J_l(w) = I + (1 - cos theta) / theta^2 [w]x + (theta - sin theta) / theta^3 [w]x^2. The first
// coefficient is written 2 HalfSinc^2, which has no cancellation at any angle.
Matrix3d LeftJacobian(const Vector3d& w) {
  const double theta = w.norm();
  const double half_sinc = HalfSinc(theta);
  const double b = 2.0 * half_sinc * half_sinc;
  const double c = theta < kSmallAngle ? 1.0 / 6.0 - theta * theta / 120.0
                                       : (theta - std::sin(theta)) / (theta * theta * theta);
  const Matrix3d W = Hat(w);
  return Matrix3d::Identity() + b * W + c * W * W;
}

// J_l(w)^-1 = I - [w]x / 2 + (1 - (theta/2) cot(theta/2)) / theta^2 [w]x^2; singular at 2 pi.
Matrix3d InverseLeftJacobian(const Vector3d& w) {
  const double theta = w.norm();
  const double half = 0.5 * theta;
  const double d = theta < kSmallAngle
                       ? 1.0 / 12.0 + theta * theta / 720.0
                       : (1.0 - half * std::cos(half) / std::sin(half)) / (theta * theta);
  const Matrix3d W = Hat(w);
  return Matrix3d::Identity() - 0.5 * W + d * W * W;
}

// Rotation vector of a unit quaternion without flipping its sign: angle 2 atan2(|v|, w) in
// [0, 2 pi), so that QuaternionExp(QuaternionLog(q)) == q.
Vector3d QuaternionLog(const Quaterniond& q) {
  const double n = q.vec().norm();
  // Near the identity atan2(n, w) / n -> 1 / w; the series avoids 0 / 0 at n = 0.
  const double angle_over_n = q.w() > 0.0 && n < 1e-8
                                  ? 2.0 / q.w() * (1.0 - n * n / (3.0 * q.w() * q.w()))
                                  : 2.0 * std::atan2(n, q.w()) / n;
  return angle_over_n * q.vec();
}

}  // namespace

PoseParameters PoseParametersFromIsometry(const Eigen::Isometry3d& T) {
  PoseParameters x;
  x.head<3>() = T.translation();
  x.tail<4>() = Quaterniond(T.linear()).normalized().coeffs();
  return x;
}

Eigen::Isometry3d IsometryFromPoseParameters(const double* x) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Map<const Quaterniond>(x + 3).normalized().toRotationMatrix();
  T.translation() = Map<const Vector3d>(x);
  return T;
}

bool Se3Manifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  const Map<const Vector3d> t(x);
  const Map<const Quaterniond> q(x + 3);
  const Map<const Vector3d> v(delta);
  const Map<const Vector3d> w(delta + 3);
  const Quaterniond dq = QuaternionExp(w);
  const Vector3d t_out = dq * t + LeftJacobian(w) * v;
  const Quaterniond q_out = dq * q;
  Map<Vector3d> t_plus(x_plus_delta);
  Map<Quaterniond> q_plus(x_plus_delta + 3);
  t_plus = t_out;
  q_plus = q_out;
  return true;
}

bool Se3Manifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  const Quaterniond q_y = Map<const Quaterniond>(y + 3).normalized();
  const Quaterniond q_x = Map<const Quaterniond>(x + 3).normalized();
  // y * x^-1 = (q_y q_x^*, t_y - R(q_y q_x^*) t_x).
  const Quaterniond q_rel = q_y * q_x.conjugate();
  const Vector3d t_rel = Map<const Vector3d>(y) - q_rel * Map<const Vector3d>(x);
  const Vector3d w = QuaternionLog(q_rel);
  const Vector3d v = InverseLeftJacobian(w) * t_rel;
  Map<Eigen::Matrix<double, kPoseTangentSize, 1>> delta(y_minus_x);
  delta << v, w;
  return v.allFinite() && w.allFinite();
}

PlusJacobianMatrix Se3PlusJacobian(const double* x) {
  const Map<const Vector3d> t(x);
  const Map<const Quaterniond> q(x + 3);
  PlusJacobianMatrix P = PlusJacobianMatrix::Zero();
  P.block<3, 3>(0, 0).setIdentity();
  P.block<3, 3>(0, 3) = -Hat(t);
  P.block<3, 3>(3, 3) = 0.5 * (q.w() * Matrix3d::Identity() - Hat(q.vec()));
  P.block<1, 3>(6, 3) = -0.5 * q.vec().transpose();
  return P;
}

// For a unit quaternion the rotation block B of MinusJacobian satisfies B * P_q = I (P_q the
// rotation block of PlusJacobian) and B q = 0; the translation row adds [t]x B to cancel the
// -[t]x of PlusJacobian. So M P = I and M (0, q) = 0, which makes M the pseudo-inverse.
MinusJacobianMatrix Se3PlusJacobianPseudoInverse(const double* x) {
  const Map<const Vector3d> t(x);
  const Map<const Quaterniond> q(x + 3);
  Eigen::Matrix<double, 3, 4> B;
  B.leftCols<3>() = 2.0 * (q.w() * Matrix3d::Identity() + Hat(q.vec()));
  B.col(3) = -2.0 * q.vec();
  MinusJacobianMatrix M = MinusJacobianMatrix::Zero();
  M.block<3, 3>(0, 0).setIdentity();
  M.block<3, 4>(0, 3) = Hat(t) * B;
  M.block<3, 4>(3, 3) = B;
  return M;
}

bool Se3Manifold::PlusJacobian(const double* x, double* jacobian) const {
  Map<PlusJacobianMatrix> out(jacobian);
  out = Se3PlusJacobian(x);
  return true;
}

bool Se3Manifold::MinusJacobian(const double* x, double* jacobian) const {
  Map<MinusJacobianMatrix> out(jacobian);
  out = Se3PlusJacobianPseudoInverse(x);
  return true;
}

}  // namespace internal
}  // namespace vkslam
