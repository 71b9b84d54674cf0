// Vulkan paths of the sampling kernels: one submit each (random, curvature, LOAM smoothness),
// two for normal-space sampling (cell counts come back to the host for the quotas).
#include <vector>

#include "vkslam/engine/vulkan/command_stream.h"
#include "vkslam/kernels/points/point_kernels_backends.h"

namespace vkslam {
namespace internal {
namespace {

using engine::Access;

shader::SamplingPush MakePush(size_t n) {
  shader::SamplingPush push{};
  push.size = shader::ivec4(int(n), 0, 0, 0);
  return push;
}

int Bits(uint32_t value) { return int(value); }  // the push stores uint bits in int slots

// The kernel that writes the keep mask of n points, and its groups (one invocation per word).
struct MaskKernel {
  const engine::ComputeKernel& kernel;
  FoldedGroups groups;
};
MaskKernel MaskKernelFor(engine::VulkanDevice& device, engine::ShaderId shader, uint32_t bindings,
                         size_t n) {
  const engine::Workgroup wg = LinearWorkgroup(device);
  return {device.Kernel(shader, bindings, sizeof(shader::SamplingPush), wg),
          FoldedGroupsFor(KeepWords(n), wg.x)};
}

// Vectors as the shaders' vec4: w = 0 (normals), or with flag_finite (ring points) w = 1 where
// the point is finite and (0, 0, 0, 0) for a missing (NaN) return.
std::vector<Eigen::Vector4f> Vec4(const Eigen::Vector3f* v, size_t n, bool flag_finite) {
  std::vector<Eigen::Vector4f> out(n);
  for (size_t i = 0; i < n; ++i) {
    if (!flag_finite) {
      out[i] << v[i], 0.0f;
    } else if (v[i].allFinite()) {
      out[i] << v[i], 1.0f;
    } else {
      out[i].setZero();
    }
  }
  return out;
}

}  // namespace

void RandomKeepVulkan(engine::VulkanDevice& device, size_t n, uint32_t seed, uint32_t limit,
                      uint32_t* words) {
  engine::DeviceBuffer& mask = device.Workspace("sampling.keep", KeepWords(n) * 4);
  shader::SamplingPush push = MakePush(n);
  push.size.y = Bits(seed);
  push.params.x = Bits(limit);
  engine::CommandStream stream(device);
  const MaskKernel random = MaskKernelFor(device, engine::ShaderId::kSamplingRandom, 1, n);
  stream.Dispatch(random.kernel, {{&mask, Access::kWrite}}, push, random.groups.x, random.groups.y);
  stream.Download(mask, words, KeepWords(n) * 4);
  stream.Submit();
}

void CurvatureKeepVulkan(engine::VulkanDevice& device, const float* curvature, size_t n,
                         float threshold, uint32_t* words) {
  engine::DeviceBuffer& values = device.Workspace("sampling.curvature", n * sizeof(float));
  engine::DeviceBuffer& mask = device.Workspace("sampling.keep", KeepWords(n) * 4);
  shader::SamplingPush push = MakePush(n);
  push.values.x = threshold;
  engine::CommandStream stream(device);
  stream.Upload(values, curvature, n * sizeof(float));
  const MaskKernel keep = MaskKernelFor(device, engine::ShaderId::kSamplingCurvature, 2, n);
  stream.Dispatch(keep.kernel, {{&values, Access::kRead}, {&mask, Access::kWrite}}, push,
                  keep.groups.x, keep.groups.y);
  stream.Download(mask, words, KeepWords(n) * 4);
  stream.Submit();
}

void NormalSpaceVulkan(engine::VulkanDevice& device, const Eigen::Vector3f* normals, size_t n,
                       const NormalSpaceRule& rule, size_t target, uint32_t* words) {
  const size_t cells = size_t(6 * rule.side * rule.side);
  const std::vector<Eigen::Vector4f> normals4 = Vec4(normals, n, false);
  engine::DeviceBuffer& normal_buffer = device.Workspace("sampling.normals", n * 16);
  engine::DeviceBuffer& counts_buffer = device.Workspace("sampling.cell_counts", cells * 4);
  engine::DeviceBuffer& rule_buffer = device.Workspace("sampling.cell_rule", cells * 8);
  engine::DeviceBuffer& mask = device.Workspace("sampling.keep", KeepWords(n) * 4);
  shader::SamplingPush push = MakePush(n);
  push.size.y = Bits(rule.seed);
  push.size.z = rule.side;
  const engine::Workgroup wg = LinearWorkgroup(device);

  std::vector<uint32_t> counts(cells, 0u);
  engine::CommandStream stream(device);
  stream.Upload(normal_buffer, normals4.data(), n * 16);
  stream.Upload(counts_buffer, counts.data(), cells * 4);
  const engine::ComputeKernel& count_kernel =
      device.Kernel(engine::ShaderId::kSamplingNormalCells, 2, sizeof(shader::SamplingPush), wg);
  const FoldedGroups groups = FoldedGroupsFor(n, wg.x);
  stream.Dispatch(count_kernel,
                  {{&normal_buffer, Access::kRead}, {&counts_buffer, Access::kReadWrite}}, push,
                  groups.x, groups.y);
  stream.Download(counts_buffer, counts.data(), cells * 4);
  stream.Submit();

  const std::vector<uint32_t> cell_rule = NormalSpaceCellRule(counts, target);
  stream.Upload(rule_buffer, cell_rule.data(), cells * 8);
  const MaskKernel keep = MaskKernelFor(device, engine::ShaderId::kSamplingNormalKeep, 3, n);
  stream.Dispatch(
      keep.kernel,
      {{&normal_buffer, Access::kRead}, {&rule_buffer, Access::kRead}, {&mask, Access::kWrite}},
      push, keep.groups.x, keep.groups.y);
  stream.Download(mask, words, KeepWords(n) * 4);
  stream.Submit();
}

void LoamSmoothnessVulkan(engine::VulkanDevice& device, const Eigen::Vector3f* points, size_t n,
                          int width, int half_window, float* smoothness) {
  const std::vector<Eigen::Vector4f> points4 = Vec4(points, n, true);
  engine::DeviceBuffer& point_buffer = device.Workspace("sampling.ring_points", n * 16);
  engine::DeviceBuffer& out = device.Workspace("sampling.smoothness", n * sizeof(float));
  shader::SamplingPush push = MakePush(n);
  push.size.w = width;
  push.params.y = half_window;
  const engine::Workgroup wg = LinearWorkgroup(device);
  const engine::ComputeKernel& kernel =
      device.Kernel(engine::ShaderId::kSamplingLoam, 2, sizeof(shader::SamplingPush), wg);
  const FoldedGroups groups = FoldedGroupsFor(n, wg.x);
  engine::CommandStream stream(device);
  stream.Upload(point_buffer, points4.data(), n * 16);
  stream.Dispatch(kernel, {{&point_buffer, Access::kRead}, {&out, Access::kWrite}}, push, groups.x,
                  groups.y);
  stream.Download(out, smoothness, n * sizeof(float));
  stream.Submit();
}

}  // namespace internal
}  // namespace vkslam
