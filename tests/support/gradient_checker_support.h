// ceres::GradientChecker results compared as the Jacobian tests need (shared by the solver and
// kernel Jacobian tests).
#pragma once

#include <algorithm>
#include <cmath>

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

// ceres::GradientChecker::ProbeResults holds Eigen matrices that Debian's (uninstrumented)
// libceres allocates with plain malloc; under AddressSanitizer Eigen stops trusting malloc's
// alignment (it tests __SANITIZE_ADDRESS__) and frees them as its own over-aligned blocks, which
// ASan rightly reports. The probes therefore run in the non-sanitized builds only.
#if defined(__SANITIZE_ADDRESS__)
#define VKSLAM_SKIP_GRADIENT_CHECKER_UNDER_ASAN()                                              \
  GTEST_SKIP() << "ceres::GradientChecker results cross the uninstrumented libceres with a "    \
                  "different Eigen allocation scheme under ASan; checked in the other builds"
#else
#define VKSLAM_SKIP_GRADIENT_CHECKER_UNDER_ASAN() \
  do {                                            \
  } while (0)
#endif

namespace vkslam::testing {

// GradientChecker's own verdict tests every entry by relative error, which entries that are zero
// up to rounding (1e-17 against a numeric 1e-13) fail. Its local (tangent) Jacobians are
// compared here instead by the worst relative error over the entries above 1e-9 of the largest,
// and by relative Frobenius norm.
struct JacobianMismatch {
  double worst_relative_entry = 0.0;
  double relative_frobenius = 0.0;
};

inline JacobianMismatch Mismatch(const ceres::GradientChecker::ProbeResults& results) {
  const ceres::Matrix& J = results.local_jacobians[0];
  const ceres::Matrix& J_numeric = results.local_numeric_jacobians[0];
  JacobianMismatch out;
  const double largest = J_numeric.cwiseAbs().maxCoeff();
  for (Eigen::Index i = 0; i < J.size(); ++i) {
    const double scale = std::max(std::abs(J.data()[i]), std::abs(J_numeric.data()[i]));
    if (scale < 1e-9 * largest) continue;
    out.worst_relative_entry =
        std::max(out.worst_relative_entry, std::abs(J.data()[i] - J_numeric.data()[i]) / scale);
  }
  out.relative_frobenius = (J - J_numeric).norm() / J_numeric.norm();
  return out;
}

}  // namespace vkslam::testing
