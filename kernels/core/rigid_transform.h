// The one rule for "is this a rigid transform" and the one pose-error measure, shared by every
// layer that takes a pose from a caller (kernels, solvers, registration, the CLI) or compares two.
//
// Rigid: a 4x4 matrix [R t; 0 0 0 1] with every entry finite, every entry of R^T R - I and of
// (last row - (0 0 0 1)) within kRigidTolerance in absolute value, and det R > 0.
//
// The tolerance, 1e-5, is the loosest of the needs and the tightest that accepts what callers
// pass: a rotation written to a text file with 6 significant digits (each entry off by up to
// 5e-7, R^T R by up to ~3e-6), a float rotation cast to double (~1e-7), and poses composed in
// double (~1e-15); it still rejects a scaled matrix (1.0001 R: 2e-4) and a shear. Callers that
// then use R as exact (the CLI's --init) re-orthonormalise it.
#pragma once

#include <Eigen/Geometry>
#include <string>

namespace vkslam {

constexpr double kRigidTolerance = 1e-5;

// Empty when m is rigid by the rule above; else which part fails, with its value
// (e.g. "max |R^T R - I| = 0.002"). Never throws.
std::string RigidTransformViolation(const Eigen::Matrix4d& m);
inline bool IsRigidTransform(const Eigen::Matrix4d& m) {
  return RigidTransformViolation(m).empty();
}
// Throws vkslam::Error (kInvalidArgument) "<what> is not a rigid transform: <violation> (rule)"
// when m is not rigid.
void CheckRigidTransform(const Eigen::Matrix4d& m, const std::string& what);

// The rotation angle of R in degrees, in [0, 180]: acos((trace R - 1) / 2), computed as atan2 of
// (2 sin, 2 cos) so that small angles keep their precision. R must be a rotation.
double RotationAngleDeg(const Eigen::Matrix3d& R);

// The difference of two poses as tests, the CLI's --reference and evaluations report it: the
// rotation angle (deg) and the translation length (m) of T_a^-1 T_b.
struct PoseError {
  double rotation_deg = 0.0;
  double translation_m = 0.0;
};
PoseError ComputePoseError(const Eigen::Isometry3d& T_a, const Eigen::Isometry3d& T_b);

}  // namespace vkslam
