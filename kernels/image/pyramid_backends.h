// Internal: the two implementations behind BuildDepthPyramid (inputs already validated).
#pragma once

#include <vector>

#include "vkslam/engine/vulkan/vulkan_device.h"
#include "vkslam/kernels/image/pyramid.h"

namespace vkslam {
namespace internal {

// Size of level l + 1 from level l: ceil(w / 2) x ceil(h / 2).
inline int CoarserSize(int size) { return (size + 1) / 2; }

void BuildDepthPyramidCpu(const DepthImageF32& depth_m, const PyramidOptions& options,
                          int threads, std::vector<DepthImageF32>* levels);
// One level from the one above (fine_w x fine_h, sanitized metres) into coarse
// (CoarserSize(fine_w) x CoarserSize(fine_h)): depth_downsample.comp's twin.
void DownsampleDepthCpu(const float* fine, int fine_w, int fine_h, float max_depth_jump_ratio,
                        int threads, float* coarse);
void BuildDepthPyramidVulkan(engine::VulkanDevice& device, const DepthImageF32& depth_m,
                             const PyramidOptions& options, std::vector<DepthImageF32>* levels);

}  // namespace internal
}  // namespace vkslam
