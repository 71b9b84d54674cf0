// Internal: the implementations behind kernels/points/point_normals.h and kernels/points/point_sampling.h,
// called after kernels/points/point_normals.cpp / point_sampling.cpp validated the inputs, and the
// record forms that leave results in device buffers, so a caller can chain them after other
// dispatches (e.g. the k-NN search) in one CommandStream.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "vkslam/engine/vulkan/command_stream.h"
#include "vkslam/engine/vulkan/vulkan_device.h"
#include "vkslam/kernels/core/dispatch_internal.h"
#include "vkslam/shaders/common/glsl_cpp.h"

namespace vkslam {
namespace shader {
#include "vkslam/shaders/common/point_kernels_layout.h"
}  // namespace shader
namespace internal {

// The device's image workgroup flattened (64 invocations on CPU devices, 128 on GPUs).
inline engine::Workgroup LinearWorkgroup(const engine::VulkanDevice& device) {
  const engine::Workgroup image = device.ImageWorkgroup();
  return {image.x * image.y, 1, 1};
}

// ---- k-NN normals and GICP covariances ----

// The push constants of a validated call: size = (N, k, min_neighbours, output bits
// VKSLAM_POINT_NORMALS_WRITE_*), viewpoint_epsilon = (viewpoint, epsilon).
shader::PointNormalsPush MakePointNormalsPush(size_t n, int k, int min_neighbours,
                                              const Eigen::Vector3f& viewpoint, float epsilon,
                                              int outputs);

// CPU twin over raw arrays: points (N), neighbours (N x k, entries outside [0, N) are skipped,
// as the shader skips them). normals (N vec4: n, curvature) and covariances (2 N vec4: (xx,
// xy, xz, yy), (yz, zz, 0, 0)) are written when non-null (and their output bit is set).
void PointNormalsCpu(const Eigen::Vector3f* points, const int32_t* neighbours,
                     const shader::PointNormalsPush& push, int threads, Eigen::Vector4f* normals,
                     Eigen::Vector4f* covariances);

// Records point_normals.comp reading `points` (N vec4, w unused) and `neighbours` (N x k
// int32) already on the device, writing `normals` (N vec4) and / or `covariances` (2 N vec4)
// as push.size.w asks; a buffer not asked for may be null. Nothing is uploaded or downloaded.
void RecordPointNormalsVulkan(engine::VulkanDevice& device, engine::CommandStream& stream,
                              const engine::DeviceBuffer& points,
                              const engine::DeviceBuffer& neighbours,
                              const shader::PointNormalsPush& push,
                              const engine::DeviceBuffer* normals,
                              const engine::DeviceBuffer* covariances);

// Host arrays in, host arrays out, one submit (uploads points as vec4 and the lists).
void PointNormalsVulkan(engine::VulkanDevice& device, const Eigen::Vector3f* points,
                        const int32_t* neighbours, const shader::PointNormalsPush& push,
                        Eigen::Vector4f* normals, Eigen::Vector4f* covariances);

// ---- sampling ----
// Keep masks are bit sets: word w holds points 32 w .. 32 w + 31, bit b = point 32 w + b.

inline size_t KeepWords(size_t n) { return (n + 31) / 32; }

// Random: keep i when PointHash(seed, i) <= limit.
void RandomKeepCpu(size_t n, uint32_t seed, uint32_t limit, int threads, uint32_t* words);
void RandomKeepVulkan(engine::VulkanDevice& device, size_t n, uint32_t seed, uint32_t limit,
                      uint32_t* words);

// Curvature: keep i when curvature[i] >= threshold.
void CurvatureKeepCpu(const float* curvature, size_t n, float threshold, int threads,
                      uint32_t* words);
void CurvatureKeepVulkan(engine::VulkanDevice& device, const float* curvature, size_t n,
                         float threshold, uint32_t* words);

// Normal-space sampling in two steps: per-cell counts (cells = 6 side^2, NormalCubeCell), then,
// with the host's per-cell rule (2 words per cell: enabled, hash limit), the keep mask.
struct NormalSpaceRule {
  int side = 0;
  uint32_t seed = 0;
};
void NormalSpaceCpu(const Eigen::Vector3f* normals, size_t n, const NormalSpaceRule& rule,
                    size_t target, int threads, uint32_t* words);
void NormalSpaceVulkan(engine::VulkanDevice& device, const Eigen::Vector3f* normals, size_t n,
                       const NormalSpaceRule& rule, size_t target, uint32_t* words);
// The per-cell rule from the counts (shared by both backends; kernels/points/point_sampling.cpp).
std::vector<uint32_t> NormalSpaceCellRule(const std::vector<uint32_t>& counts, size_t target);

// LOAM smoothness of an organized ring scan (N = width x rings; NaN points are missing):
// smoothness[i] >= 0, or -1 where undefined.
void LoamSmoothnessCpu(const Eigen::Vector3f* points, size_t n, int width, int half_window,
                       int threads, float* smoothness);
void LoamSmoothnessVulkan(engine::VulkanDevice& device, const Eigen::Vector3f* points, size_t n,
                          int width, int half_window, float* smoothness);

}  // namespace internal
}  // namespace vkslam

namespace vkslam::shader {
// The C++ view of the push constants must match the std430 layout the shaders see.
static_assert(sizeof(PointNormalsPush) == 32 &&
              offsetof(PointNormalsPush, viewpoint_epsilon) == 16);
static_assert(sizeof(SamplingPush) == 48 && offsetof(SamplingPush, params) == 16 &&
              offsetof(SamplingPush, values) == 32);
}  // namespace vkslam::shader
