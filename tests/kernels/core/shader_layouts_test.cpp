// The shared shader-side primitives of shaders/common/ as the CPU twins run them: the rigid
// transform (se3.glsl), the camera seam (camera.glsl), the normal-equation sums and their
// unpacking (normal_equations.glsl, kernels/core/normal_equations_internal.h), and the folded
// 1-D dispatch shape (kernels/core/dispatch_internal.h), each against its definition.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "vkslam/kernels/core/dispatch_internal.h"
#include "vkslam/kernels/core/normal_equations_internal.h"
#include "vkslam/kernels/core/shader_packing_internal.h"

namespace vkslam {
namespace shader {
namespace {
#include "vkslam/shaders/common/camera.glsl"
#include "vkslam/shaders/common/normal_equations.glsl"
#include "vkslam/shaders/common/se3.glsl"
}  // namespace
}  // namespace shader

namespace testing {
namespace {

Eigen::Vector3f ToEigen(const shader::vec3& v) { return {v.x, v.y, v.z}; }

TEST(FoldedGroups, CoverTheItemsWithAtMost65535GroupsAlongX) {
  const uint32_t g = 64;
  const size_t cases[] = {0,
                          1,
                          63,
                          64,
                          65,
                          size_t(internal::kMaxFoldedGroupsX) * g,
                          size_t(internal::kMaxFoldedGroupsX) * g + 1,
                          size_t(3) * internal::kMaxFoldedGroupsX * g + 17};
  for (size_t items : cases) {
    const internal::FoldedGroups f = internal::FoldedGroupsFor(items, g);
    EXPECT_GE(f.x, 1u) << items;
    EXPECT_LE(f.x, internal::kMaxFoldedGroupsX) << items;
    const size_t groups = std::max<size_t>(1, (items + g - 1) / g);
    // Enough invocations, and the last row is needed (no idle row of groups).
    EXPECT_GE(size_t(f.x) * f.y, groups) << items;
    EXPECT_LT(size_t(f.x) * (f.y - 1), groups) << items;
  }
  EXPECT_EQ(internal::FoldedGroupsFor(size_t(internal::kMaxFoldedGroupsX) * g, g).y, 1u);
  EXPECT_EQ(internal::FoldedGroupsFor(size_t(internal::kMaxFoldedGroupsX) * g + 1, g).y, 2u);
}

TEST(Se3Rows, TransformPointAndRotateVectorMatchEigen) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d axis = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    const Eigen::Isometry3d T =
        Eigen::Translation3d(u(rng), u(rng), u(rng)) * Eigen::AngleAxisd(2.0 * u(rng), axis);
    const shader::Se3Rows rows = internal::PackSe3Rows(T);
    // The double overload rounds T to float first: the same rows as the float one.
    const shader::Se3Rows from_float =
        internal::PackSe3Rows(Eigen::Matrix4f(T.matrix().cast<float>()));
    EXPECT_EQ(0, std::memcmp(&rows, &from_float, sizeof(rows)));
    const Eigen::Vector3d p(u(rng), u(rng), 2.0 + u(rng));
    const shader::vec3 q = shader::TransformPoint(rows, shader::vec3(p.x(), p.y(), p.z()));
    EXPECT_LT((ToEigen(q).cast<double>() - T * p).norm(), 1e-5) << trial;
    const shader::vec3 n = shader::RotateVector(rows, shader::vec3(p.x(), p.y(), p.z()));
    EXPECT_LT((ToEigen(n).cast<double>() - T.linear() * p).norm(), 1e-5) << trial;
    const shader::mat3 R = shader::RotationOf(rows);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) EXPECT_EQ(R[c][r], float(T.linear()(r, c))) << r << c;
    }
  }
}

TEST(CameraLayout, ProjectInvertsUnprojectAndFollowsThePinholeConvention) {
  const PinholeIntrinsics k{517.3f, 516.5f, 318.6f, 255.3f};
  const shader::CameraLayout camera = internal::PackCamera(k);
  EXPECT_EQ(camera.inverse_focal.x, 1.0f / k.fx);
  EXPECT_EQ(camera.inverse_focal.y, 1.0f / k.fy);
  for (float v : {0.0f, 100.0f, 479.0f}) {
    for (float u : {0.0f, 318.6f, 639.0f}) {
      const float z = 1.25f;
      const shader::vec3 p = shader::Unproject(camera, shader::vec2(u, v), z);
      // camera.h: (u, v) at depth z is ((u - cx) z / fx, (v - cy) z / fy, z).
      EXPECT_NEAR(p.x, (u - k.cx) * z / k.fx, 1e-6f);
      EXPECT_NEAR(p.y, (v - k.cy) * z / k.fy, 1e-6f);
      EXPECT_EQ(p.z, z);
      const shader::vec2 uv = shader::Project(camera, p);
      EXPECT_NEAR(uv.x, u, 1e-3f) << u << " " << v;
      EXPECT_NEAR(uv.y, v, 1e-3f) << u << " " << v;
    }
  }
  EXPECT_EQ(shader::FocalLengths(camera).x, k.fx);
  EXPECT_EQ(shader::FocalLengths(camera).y, k.fy);
}

TEST(NormalSums, UnpackGivesTheWeightedNormalEquationsOfTheRows) {
  // Rows with small integer entries: every float product and sum is exact.
  const shader::vec3 a(1.0f, -2.0f, 3.0f), q(0.0f, 1.0f, 2.0f);
  const shader::ResidualRow row = shader::RowFromPointDerivative(a, q, 4.0f);
  shader::NormalSums s = shader::ZeroSums();
  s = shader::AddResidual(s, row, 2.0f, 5.0f);
  s = shader::AddResidual(s, shader::NoResidual(shader::kRowRejected), 9.0f, 7.0f);
  s = shader::AddResidual(s, shader::NoResidual(shader::kRowNoCandidate), 9.0f, 7.0f);
  double total[internal::kNormalSumsFloats] = {};
  internal::AddNormalSums(s, total);
  const NormalEquations e = internal::UnpackNormalSums(total);
  // J = (a, q x a) (normal_equations.h: d(T p)/d delta = [I, -[p]x]).
  const Eigen::Vector3d ae(1, -2, 3), qe(0, 1, 2);
  Eigen::Matrix<double, 6, 1> J;
  J << ae, qe.cross(ae);
  EXPECT_EQ(e.H, 2.0 * J * J.transpose());
  EXPECT_EQ(e.g, 2.0 * J * 4.0);
  EXPECT_EQ(e.cost, 5.0);  // only the residual row's cost
  EXPECT_EQ(e.count, 1);
  EXPECT_EQ(e.candidates, 2);  // the residual and the rejected candidate
  // The float overload reads the device's words the same way.
  float words[internal::kNormalSumsFloats];
  std::memcpy(words, &s, sizeof(words));
  const NormalEquations f = internal::UnpackNormalSums(words);
  EXPECT_EQ(f.H, e.H);
  EXPECT_EQ(f.g, e.g);
  EXPECT_EQ(f.count, e.count);
}

}  // namespace
}  // namespace testing
}  // namespace vkslam
