// Internal: a storage buffer on the device.
//
// Where the device has memory that is both device-local and host-visible (lavapipe, integrated
// GPUs, resizable BAR) the buffer lives there and is mapped, so uploads and downloads are plain
// memcpy; otherwise it is device-local and CommandStream moves data through staging buffers.
// Buffers larger than the device's maxStorageBufferRange (128 MiB on lavapipe) are refused with
// Error (kUnsupported) naming the buffer, its size and the limit.
#pragma once

#include <cstddef>
#include <string>

#include "vkslam/engine/vulkan/vulkan_device.h"

namespace vkslam::engine {

enum class MemoryKind {
  kDevice,   // storage buffer the shaders use
  kStaging,  // host-visible transfer buffer
};

class DeviceBuffer {
 public:
  DeviceBuffer(VulkanDevice& device, size_t bytes, const std::string& what,
               MemoryKind kind = MemoryKind::kDevice);
  ~DeviceBuffer();
  DeviceBuffer(const DeviceBuffer&) = delete;
  DeviceBuffer& operator=(const DeviceBuffer&) = delete;

  VkBuffer handle() const { return buffer_; }
  size_t bytes() const { return bytes_; }
  // Host pointer to the contents, or nullptr where the memory is not host-visible.
  void* mapped() const { return mapped_; }
  const std::string& what() const { return what_; }

 private:
  VulkanDevice& device_;
  std::string what_;
  size_t bytes_ = 0;
  VkBuffer buffer_ = VK_NULL_HANDLE;
  VkDeviceMemory memory_ = VK_NULL_HANDLE;
  void* mapped_ = nullptr;
};

// A DeviceBuffer of `count` elements of T (T's layout must match the shader's std430 layout).
template <typename T>
class Buffer : public DeviceBuffer {
 public:
  Buffer(VulkanDevice& device, size_t count, const std::string& what)
      : DeviceBuffer(device, count * sizeof(T), what), count_(count) {}
  size_t count() const { return count_; }

 private:
  size_t count_;
};

}  // namespace vkslam::engine
