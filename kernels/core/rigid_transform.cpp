// The rigid-transform rule and the pose error (rigid_transform.h).
#include "vkslam/kernels/core/rigid_transform.h"

#include <cmath>
#include <sstream>

#include "vkslam/engine/error.h"

namespace vkslam {

std::string RigidTransformViolation(const Eigen::Matrix4d& m) {
  std::ostringstream why;
  why.precision(3);
  if (!m.allFinite()) return "not finite";
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  const double orthonormality =
      (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double last_row = (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff();
  if (orthonormality > kRigidTolerance) {
    why << "max |R^T R - I| = " << orthonormality;
  } else if (!(R.determinant() > 0.0)) {
    why << "det R = " << R.determinant();
  } else if (last_row > kRigidTolerance) {
    why << "last row " << m(3, 0) << " " << m(3, 1) << " " << m(3, 2) << " " << m(3, 3);
  }
  return why.str();
}

void CheckRigidTransform(const Eigen::Matrix4d& m, const std::string& what) {
  const std::string violation = RigidTransformViolation(m);
  if (violation.empty()) return;
  std::ostringstream rule;
  rule << kRigidTolerance;
  ThrowInvalidArgument(what + " is not a rigid transform: " + violation + " (the rule: finite, " +
                       "|R^T R - I| and |last row - (0 0 0 1)| within " + rule.str() +
                       " per entry, det R > 0)");
}

double RotationAngleDeg(const Eigen::Matrix3d& R) {
  const Eigen::Vector3d axis(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  return std::atan2(axis.norm(), R.trace() - 1.0) * 180.0 / M_PI;
}

PoseError ComputePoseError(const Eigen::Isometry3d& T_a, const Eigen::Isometry3d& T_b) {
  const Eigen::Isometry3d d = T_a.inverse() * T_b;
  return {RotationAngleDeg(d.linear()), d.translation().norm()};
}

}  // namespace vkslam
