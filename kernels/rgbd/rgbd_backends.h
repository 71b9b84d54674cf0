// Internal: an RgbdFrame's storage and the two implementations behind RgbdFrame and
// DenseRgbdAlignment (inputs already validated by kernels/rgbd/rgbd_frame.cpp and
// kernels/rgbd/rgbd_alignment.cpp).
#pragma once

#include <memory>
#include <vector>

#include "vkslam/engine/vulkan/device_buffer.h"
#include "vkslam/engine/vulkan/vulkan_device.h"
#include "vkslam/kernels/image/normals_backends.h"
#include "vkslam/kernels/rgbd/rgbd_frame.h"
#include "vkslam/shaders/common/glsl_cpp.h"

namespace vkslam {
namespace shader {
#include "vkslam/shaders/common/rgbd_layout.h"
}  // namespace shader

namespace internal {

// One level on the CPU backend: contiguous arrays, pixel i = v * width + u.
struct RgbdLevelHost {
  std::vector<float> depth;
  std::vector<float> intensity;
  std::vector<Eigen::Vector2f> gradient;
  NormalMap normals;  // points, normals (valid unused)
};

// One level on the Vulkan backend: the same arrays as storage buffers (float, float, vec2,
// vec4, vec4).
struct RgbdLevelDevice {
  std::unique_ptr<engine::DeviceBuffer> depth;
  std::unique_ptr<engine::DeviceBuffer> intensity;
  std::unique_ptr<engine::DeviceBuffer> gradient;
  std::unique_ptr<engine::DeviceBuffer> points;
  std::unique_ptr<engine::DeviceBuffer> normals;
};

struct RgbdFrameStorage {
  Backend backend = Backend::kCpu;
  engine::VulkanDevice* device = nullptr;  // Vulkan backend only
  RgbdFrameOptions options;
  PinholeIntrinsics intrinsics;  // level 0
  std::vector<int> widths;
  std::vector<int> heights;
  std::vector<RgbdLevelHost> host;      // CPU backend
  std::vector<RgbdLevelDevice> levels;  // Vulkan backend
  std::vector<float> unfiltered_depth;  // CPU backend, bilateral filter input

  size_t pixels(int level) const { return size_t(widths[level]) * size_t(heights[level]); }
};

// The normal estimation both backends run per level (validated NormalsPush of a float image).
shader::NormalsPush FrameNormalsPush(const RgbdFrameStorage& frame, int level);
shader::BilateralPush FrameBilateralPush(const RgbdFrameStorage& frame);

void BuildRgbdFrameCpu(const RgbImage& rgb, const DepthImageU16& depth, int threads,
                       RgbdFrameStorage* frame);
void BuildRgbdFrameVulkan(engine::VulkanDevice& device, const RgbImage& rgb,
                          const DepthImageU16& depth, RgbdFrameStorage* frame);

}  // namespace internal
}  // namespace vkslam

namespace vkslam::shader {
static_assert(sizeof(ImageSizePush) == 16);
static_assert(sizeof(BilateralPush) == 32 && offsetof(BilateralPush, weights) == 16);
static_assert(sizeof(WarpPush) == 112 && offsetof(WarpPush, current_camera) == 48 &&
              offsetof(WarpPush, sizes) == 80 && offsetof(WarpPush, limits) == 96);
static_assert(sizeof(ReducePush) == 48 && offsetof(ReducePush, weighting) == 16 &&
              offsetof(ReducePush, scale) == 32);
}  // namespace vkslam::shader
