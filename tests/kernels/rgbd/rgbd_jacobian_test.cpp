// The dense alignment kernels' per-pixel Jacobian rows (shaders/common/rgbd.glsl, the functions
// both backends run) checked with ceres::GradientChecker on the SE(3) manifold of the solver:
// each cost function returns a residual computed in double from its definition and, as its
// Jacobian, the kernel's float row mapped to ambient coordinates.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <ceres/sized_cost_function.h>

#include "vkslam/tests/support/gradient_checker_support.h"
#include "vkslam/host/solvers/se3_manifold_internal.h"
#include "vkslam/kernels/core/shader_packing_internal.h"
#include "vkslam/kernels/rgbd/rgbd_backends.h"

namespace vkslam {
namespace shader {
namespace {
#include "vkslam/shaders/common/rgbd.glsl"
}  // namespace
}  // namespace shader

namespace testing {
namespace {

using Eigen::Vector3d;

// A smooth current image (intensity per pixel) with its exact gradient.
double Image(double u, double v) { return 0.5 + 0.3 * std::sin(0.05 * u) * std::cos(0.04 * v); }
Eigen::Vector2d ImageGradient(double u, double v) {
  return {0.3 * 0.05 * std::cos(0.05 * u) * std::cos(0.04 * v),
          -0.3 * 0.04 * std::sin(0.05 * u) * std::sin(0.04 * v)};
}

constexpr double kFx = 517.3, kFy = 516.5, kCx = 318.6, kCy = 255.3;

Eigen::Isometry3d Pose(const double* x) { return internal::IsometryFromPoseParameters(x); }

shader::vec3 ToVec3(const Vector3d& p) { return shader::vec3(float(p.x()), float(p.y()), float(p.z())); }

Eigen::Matrix<double, 1, 6> Row(const shader::ResidualRow& row) {
  Eigen::Matrix<double, 1, 6> J;
  J << row.translation_r.x, row.translation_r.y, row.translation_r.z, row.rotation_flag.x,
      row.rotation_flag.y, row.rotation_flag.z;
  return J;
}

// r = I(pi(T p)) - I_ref, Jacobian from PhotometricRow.
class PhotometricPixelCost : public ceres::SizedCostFunction<1, internal::kPoseAmbientSize> {
 public:
  PhotometricPixelCost(const Vector3d& p, double reference) : p_(p), reference_(reference) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Vector3d q = Pose(parameters[0]) * p_;
    const double u = kFx * q.x() / q.z() + kCx, v = kFy * q.y() / q.z() + kCy;
    residuals[0] = Image(u, v) - reference_;
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      const Eigen::Vector2d g = ImageGradient(u, v);
      const shader::ResidualRow row = shader::PhotometricRow(
          ToVec3(q), float(Image(u, v)), shader::vec2(float(g.x()), float(g.y())),
          float(reference_),
          internal::PackCamera(PinholeIntrinsics{float(kFx), float(kFy), float(kCx), float(kCy)}));
      Eigen::Map<Eigen::Matrix<double, 1, internal::kPoseAmbientSize, Eigen::RowMajor>> J(
          jacobians[0]);
      J = internal::AmbientJacobianFromTangent<1>(parameters[0], Row(row));
    }
    return true;
  }

 private:
  Vector3d p_;
  double reference_;
};

// r = n . (T p - s), Jacobian from PointToPlaneRow.
class PointToPlanePixelCost : public ceres::SizedCostFunction<1, internal::kPoseAmbientSize> {
 public:
  PointToPlanePixelCost(const Vector3d& p, const Vector3d& s, const Vector3d& n)
      : p_(p), s_(s), n_(n) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Vector3d q = Pose(parameters[0]) * p_;
    residuals[0] = n_.dot(q - s_);
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      const shader::ResidualRow row = shader::PointToPlaneRow(ToVec3(q), ToVec3(s_), ToVec3(n_));
      Eigen::Map<Eigen::Matrix<double, 1, internal::kPoseAmbientSize, Eigen::RowMajor>> J(
          jacobians[0]);
      J = internal::AmbientJacobianFromTangent<1>(parameters[0], Row(row));
    }
    return true;
  }

 private:
  Vector3d p_, s_, n_;
};

Eigen::Isometry3d SmallPose(std::mt19937& rng) {
  std::uniform_real_distribution<double> small(-0.1, 0.1);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Vector3d w(small(rng), small(rng), small(rng));
  T.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  T.translation() = Vector3d(small(rng), small(rng), small(rng));
  return T;
}

template <typename Cost>
void ExpectKernelJacobianMatches(const Cost& cost, const internal::PoseParameters& x,
                                 const char* what) {
  const internal::Se3Manifold manifold;
  const std::vector<const ceres::Manifold*> manifolds = {&manifold};
  const double* parameters[] = {x.data()};
  // GradientChecker differentiates with Ridders' method from a first step of 1 % of each
  // parameter (ridders_relative_initial_step_size = 1e-2): for the quaternion that turns the
  // camera by up to a degree, several pixels across the photometric cost's texture, and the
  // extrapolation lands on a wrong derivative; from 1e-5 it agrees to rounding.
  ceres::NumericDiffOptions numeric;
  numeric.ridders_relative_initial_step_size = 1e-5;
  ceres::GradientChecker::ProbeResults results;
  ceres::GradientChecker(&cost, &manifolds, numeric).Probe(parameters, 1e-7, &results);
  ASSERT_TRUE(results.return_value) << results.error_log;
  const JacobianMismatch m = Mismatch(results);
  // The kernel row is float: relative 1e-5 is its rounding, a wrong term is off by O(1).
  EXPECT_LT(m.relative_frobenius, 2e-5) << what << "\n" << results.error_log;
}

TEST(RgbdKernelJacobians, PhotometricRowPassesGradientChecker) {
  VKSLAM_SKIP_GRADIENT_CHECKER_UNDER_ASAN();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> pixel(50.0, 590.0), depth(0.6, 4.0);
  for (int trial = 0; trial < 20; ++trial) {
    const double z = depth(rng), u = pixel(rng), v = pixel(rng) * 0.75;
    const Vector3d p((u - kCx) * z / kFx, (v - kCy) * z / kFy, z);
    const PhotometricPixelCost cost(p, 0.4);
    ExpectKernelJacobianMatches(cost, internal::PoseParametersFromIsometry(SmallPose(rng)),
                                "photometric");
  }
}

TEST(RgbdKernelJacobians, PointToPlaneRowPassesGradientChecker) {
  VKSLAM_SKIP_GRADIENT_CHECKER_UNDER_ASAN();
  std::mt19937 rng(12);
  std::normal_distribution<double> normal;
  for (int trial = 0; trial < 20; ++trial) {
    const Vector3d p(normal(rng), normal(rng), 2.0 + 0.3 * normal(rng));
    const Vector3d n = Vector3d(normal(rng), normal(rng), -2.0).normalized();
    const PointToPlanePixelCost cost(p, p + 0.05 * Vector3d(normal(rng), normal(rng), normal(rng)), n);
    ExpectKernelJacobianMatches(cost, internal::PoseParametersFromIsometry(SmallPose(rng)),
                                "point to plane");
  }
}

}  // namespace
}  // namespace testing
}  // namespace vkslam
