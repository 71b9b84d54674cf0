// The one rigid-transform rule and pose error (kernels/core/rigid_transform.h): what passes at
// the tolerance's edges, what fails and how it is named; the pose error against known motions.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vkslam/kernels/core/rigid_transform.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam {
namespace {

Eigen::Matrix4d Rotation(double deg, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(deg * M_PI / 180.0, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T.matrix();
}

TEST(RigidTransformTest, AcceptsWhatCallersPassAndRejectsTheRest) {
  const Eigen::Matrix4d T = Rotation(37.0, {1, -2, 0.5}, {3, -4, 5});
  EXPECT_TRUE(IsRigidTransform(T));
  // Written with 6 significant digits (a text file), or cast through float: still rigid.
  Eigen::Matrix4d rounded = T;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) rounded(i, j) = std::round(T(i, j) * 1e6) / 1e6;
  }
  EXPECT_TRUE(IsRigidTransform(rounded)) << RigidTransformViolation(rounded);
  EXPECT_TRUE(IsRigidTransform(T.cast<float>().cast<double>()));
  // Scaled by 1 + 1e-5 (R^T R off by 2e-5), reflected, sheared, a wrong last row, NaN: not.
  Eigen::Matrix4d scaled = T;
  scaled.topLeftCorner<3, 3>() *= 1.00001;
  EXPECT_NE(RigidTransformViolation(scaled).find("max |R^T R - I|"), std::string::npos);
  Eigen::Matrix4d reflected = T;
  reflected.col(2).head<3>() *= -1.0;
  EXPECT_NE(RigidTransformViolation(reflected).find("det R"), std::string::npos);
  Eigen::Matrix4d sheared = T;
  sheared(0, 1) += 1e-3;
  EXPECT_FALSE(IsRigidTransform(sheared));
  Eigen::Matrix4d last_row = T;
  last_row(3, 0) = 1e-4;
  EXPECT_NE(RigidTransformViolation(last_row).find("last row"), std::string::npos);
  Eigen::Matrix4d nan = T;
  nan(1, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(RigidTransformViolation(nan), "not finite");
  testing::ExpectError([&] { CheckRigidTransform(scaled, "--init pose.txt"); },
                       Error::Category::kInvalidArgument,
                       "--init pose.txt is not a rigid transform: max |R^T R - I|");
  CheckRigidTransform(T, "fine");  // no throw
}

TEST(RigidTransformTest, PoseErrorIsTheAngleAndLengthOfTheRelativeMotion) {
  const Eigen::Isometry3d a(Rotation(20.0, {0, 0, 1}, {1, 2, 3}));
  for (double deg : {0.0, 1e-7, 0.5, 10.0, 90.0, 179.9}) {
    const Eigen::Isometry3d d(Rotation(deg, {1, 1, 0}, {0.03, 0, -0.04}));
    const PoseError e = ComputePoseError(a, a * d);
    EXPECT_NEAR(e.rotation_deg, deg, 1e-9 * std::max(1.0, deg)) << deg;
    EXPECT_NEAR(e.translation_m, 0.05, 1e-12) << deg;
    EXPECT_NEAR(RotationAngleDeg(d.linear()), deg, 1e-9 * std::max(1.0, deg));
  }
  // Small angles keep their relative precision (acos would lose them near 0).
  const Eigen::Matrix3d tiny = Eigen::AngleAxisd(1e-9, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_NEAR(RotationAngleDeg(tiny), 1e-9 * 180.0 / M_PI, 1e-20);
}

}  // namespace
}  // namespace vkslam
