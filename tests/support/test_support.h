// Shared test helpers: one context per backend per test binary (with Vulkan validation on),
// backend parameterization, synthetic depth scenes and fixtures from tests/data.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <functional>
#include <memory>
#include <ostream>
#include <string>

#include "vkslam/vkslam.h"

namespace vkslam {
// How GoogleTest prints a backend parameter.
inline void PrintTo(Backend backend, std::ostream* os) { *os << EnumName(backend); }
}  // namespace vkslam

namespace vkslam::testing {

// The shared context for `backend` (kCpu or kVulkan). Vulkan contexts enable the validation
// layer; ExpectNoValidationMessages() checks it stayed silent. Calls GTEST_SKIP-worthy
// conditions through SkipReason().
Context& SharedContext(Backend backend);

// Non-empty when tests for `backend` cannot run here: no Vulkan device, or VKSLAM_BACKEND=cpu
// (which stands for "this machine has no Vulkan" in tools/test.sh).
std::string SkipReason(Backend backend);

// Fails the current test when the validation layer logged anything since the last call.
void ExpectNoValidationMessages();

#define VKSLAM_SKIP_UNLESS(backend)                        \
  do {                                                     \
    const std::string reason = SkipReason(backend);        \
    if (!reason.empty()) GTEST_SKIP() << reason;           \
  } while (0)

// Test fixture parameterized by backend; TearDown checks validation messages.
class BackendTest : public ::testing::TestWithParam<Backend> {
 protected:
  void SetUp() override { VKSLAM_SKIP_UNLESS(GetParam()); }
  void TearDown() override { ExpectNoValidationMessages(); }
  Context& context() { return SharedContext(GetParam()); }
};

// Fixture for tests that compare the two backends.
class ParityTest : public ::testing::Test {
 protected:
  void SetUp() override { VKSLAM_SKIP_UNLESS(Backend::kVulkan); }
  void TearDown() override { ExpectNoValidationMessages(); }
  Context& cpu() { return SharedContext(Backend::kCpu); }
  Context& gpu() { return SharedContext(Backend::kVulkan); }
};

std::string BackendParamName(const ::testing::TestParamInfo<Backend>& info);

#define VKSLAM_INSTANTIATE_BACKENDS(suite)                                              \
  INSTANTIATE_TEST_SUITE_P(Backends, suite,                                              \
                           ::testing::Values(::vkslam::Backend::kCpu,                    \
                                             ::vkslam::Backend::kVulkan),                \
                           ::vkslam::testing::BackendParamName)

// Expects call() to throw a vkslam::Error of `category` whose message contains `fragment`.
void ExpectError(const std::function<void()>& call, Error::Category category,
                 const std::string& fragment);

// Path of a file under tests/data.
std::string DataPath(const std::string& relative);
// Path of a folder of the shared data (../shared/data, or $VKSLAM_SHARED_DATA when set); tests
// that need it skip when it is absent.
std::string SharedDataFolder(const std::string& name);

// Rotation angle (deg) and translation (m) of T_a^-1 T_b (kernels/core/rigid_transform.h).
using ::vkslam::PoseError;
inline PoseError Compare(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return ComputePoseError(a, b);
}

// The four TUM depth frames bundled in tests/data.
std::vector<std::string> BundledTumDepthFrames();

// True in the AddressSanitizer + UBSan build (tools/test.sh step 4). There the CPU twins run at
// -O1 under instrumentation, 5-10x slower: the longest tests check fewer frames of the same
// kind, which exercises the same code paths (the release build checks all of them).
#ifdef VKSLAM_SANITIZER_BUILD
constexpr bool kSanitizerBuild = true;
#else
constexpr bool kSanitizerBuild = false;
#endif

// BundledTumDepthFrames(), or under the sanitizers one frame of each of its two sequences.
std::vector<std::string> TumDepthFramesForThisBuild();

// Float depth (metres) of a plane n . X = offset (n unit, offset > 0 in front of the camera)
// seen by `k`; 0 where the ray misses it or hits behind the camera.
DepthImageF32 RenderPlane(int width, int height, const PinholeIntrinsics& k,
                          const Eigen::Vector3f& normal, float offset);
// Float depth of a sphere of `radius` centred at `centre`; 0 where the ray misses it.
DepthImageF32 RenderSphere(int width, int height, const PinholeIntrinsics& k,
                           const Eigen::Vector3f& centre, float radius);

// Angle in radians between two 3-vectors (the first three components of a and b).
double AngleRad(const Eigen::Vector4f& a, const Eigen::Vector4f& b);

}  // namespace vkslam::testing
