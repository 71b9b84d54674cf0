// Internal: one Vulkan instance + logical device with a compute queue, used by kernels/*_vk.cpp.
//
// Owns what every dispatch needs: the compute queue, a command pool, the pipeline cache, the
// compute kernels created so far (one per shader and workgroup shape), and the validation-layer
// message log. Device choice (ChooseDevice): discrete GPU > integrated > virtual > CPU (lavapipe),
// among devices with Vulkan >= 1.1 and a compute queue; a CPU device only when the caller accepts
// one.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "vkslam/engine/context.h"
#include "vkslam/engine/vulkan/vulkan_api.h"
#include "vkslam/shaders/shader_id.h"

namespace vkslam::engine {

class ComputeKernel;
class DeviceBuffer;

// Local workgroup shape of a 2-D (image) kernel, chosen per device.
struct Workgroup {
  uint32_t x = 1, y = 1, z = 1;
  bool operator<(const Workgroup& o) const {
    return x != o.x ? x < o.x : (y != o.y ? y < o.y : z < o.z);
  }
};

// Parses a device index given as text (VKSLAM_DEVICE): a whole decimal number in
// [0, device_count). Throws Error (kInvalidArgument) naming `origin`, the text and the valid
// indices otherwise (no sign, no hex, no trailing characters).
int ParseDeviceIndex(const std::string& text, const std::string& origin, size_t device_count);

// The index into `devices` to open. forced >= 0 picks that device (Error kInvalidArgument when out
// of range, kDevice when unusable), whatever its type. forced == -1 picks the best usable device
// by type; with accept_cpu_device false a CPU implementation is never picked. Throws Error
// (kDevice) with the reason (naming the devices passed over) when nothing fits.
int ChooseDevice(const std::vector<DeviceInfo>& devices, int forced, bool accept_cpu_device);

class VulkanDevice {
 public:
  // Opens the device ChooseDevice picks from options.device_index (or VKSLAM_DEVICE, which
  // overrides it) and accept_cpu_device. Throws Error (kDevice) with the reason when no usable
  // device fits, Error (kInvalidArgument) on a bad index.
  explicit VulkanDevice(const ContextOptions& options, bool accept_cpu_device = true);
  ~VulkanDevice();
  VulkanDevice(const VulkanDevice&) = delete;
  VulkanDevice& operator=(const VulkanDevice&) = delete;

  // Enumerates devices with a temporary instance; empty with *why set when there are none.
  static std::vector<DeviceInfo> Enumerate(std::string* why);

  const VulkanApi& api() const { return api_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  VkCommandPool command_pool() const { return command_pool_; }
  VkPipelineCache pipeline_cache() const { return pipeline_cache_; }
  const DeviceInfo& info() const { return info_; }
  const VkPhysicalDeviceLimits& limits() const { return limits_; }
  bool force_staging_buffers() const { return force_staging_; }
  // A CPU implementation of Vulkan (lavapipe): the device runs on the host's own cores.
  bool is_cpu_device() const { return info_.type == "cpu"; }
  // Set by Context when Backend::kAuto (not the caller) chose this device; errors about limits
  // then say how to ask for the CPU backend instead.
  bool chosen_automatically = false;
  bool has_timestamps() const { return timestamp_period_ns_ > 0; }
  double timestamp_period_ns() const { return timestamp_period_ns_; }

  // Picks the memory type for `type_bits` with `wanted` flags; -1 when none.
  int FindMemoryType(uint32_t type_bits, VkMemoryPropertyFlags wanted) const;

  // Workgroup for kernels over images: x = the subgroup width (8 on lavapipe, 32 on most
  // GPUs, capped at 32), y so that a group has 64 invocations on CPU devices, 128 on GPUs.
  Workgroup ImageWorkgroup() const;

  // The compute kernel for `shader` (an id of the generated shader registry) with the given
  // workgroup, created on first use. Throws Error (kDevice) if the SPIR-V does not declare
  // exactly `binding_count` storage buffers (set 0, bindings 0..n-1) and a push-constant block
  // of `push_bytes` bytes.
  // `constants` feed specialization constants 3, 4, ... (compile-time values such as a window
  // size, so the device compiler can unroll).
  const ComputeKernel& Kernel(ShaderId shader, uint32_t binding_count,
                              uint32_t push_bytes, Workgroup workgroup,
                              const std::vector<uint32_t>& constants = {});

  // A device buffer kept for reuse between calls under `name` (e.g. "normals.points"), grown
  // when `bytes` exceeds its size. Reuse avoids allocating and first-touching large buffers on
  // every frame. Contents are undefined on return.
  DeviceBuffer& Workspace(const std::string& name, size_t bytes);

  // Validation-layer log (empty unless enabled).
  std::vector<std::string> validation_messages() const;
  void AddValidationMessage(const std::string& message);

  double last_device_time_ms = -1.0;
  // Every submit since the device was created, and the device time they took (timestamps;
  // submits without them add nothing).
  uint64_t submit_count = 0;
  double device_time_total_ms = 0.0;

 private:
  void Release();  // destroys every handle; safe on a partly constructed device

  VulkanApi api_;
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_device_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t queue_family_ = 0;
  VkCommandPool command_pool_ = VK_NULL_HANDLE;
  VkPipelineCache pipeline_cache_ = VK_NULL_HANDLE;
  VkPhysicalDeviceMemoryProperties memory_properties_{};
  VkPhysicalDeviceLimits limits_{};
  double timestamp_period_ns_ = 0;
  bool force_staging_ = false;
  DeviceInfo info_;
  struct KernelKey {
    ShaderId shader;
    Workgroup workgroup;
    std::vector<uint32_t> constants;
    bool operator<(const KernelKey& o) const {
      if (shader != o.shader) return shader < o.shader;
      if (workgroup < o.workgroup || o.workgroup < workgroup) return workgroup < o.workgroup;
      return constants < o.constants;
    }
  };
  std::map<KernelKey, std::unique_ptr<ComputeKernel>> kernels_;
  std::map<std::string, std::unique_ptr<DeviceBuffer>> workspaces_;
  mutable std::mutex messages_mutex_;
  std::vector<std::string> validation_messages_;
};

}  // namespace vkslam::engine
