#include "vkslam/engine/vulkan/device_buffer.h"

#include "vkslam/engine/error.h"

namespace vkslam::engine {

DeviceBuffer::DeviceBuffer(VulkanDevice& device, size_t bytes, const std::string& what,
                           MemoryKind kind)
    : device_(device), what_(what), bytes_(bytes) {
  const uint64_t limit = device.limits().maxStorageBufferRange;
  if (kind == MemoryKind::kDevice && bytes > limit) {
    throw Error(Error::Category::kUnsupported,
                "buffer '" + what + "' needs " + std::to_string(bytes >> 20) +
                    " MiB, more than the device's maxStorageBufferRange of " +
                    std::to_string(limit >> 20) + " MiB of '" + device.info().name + "'" +
                    (device.chosen_automatically ? " (picked by Backend::kAuto)" : "") +
                    "; use a smaller input, or the CPU backend, which has no such limit "
                    "(--backend cpu, Backend::kCpu or VKSLAM_BACKEND=cpu)");
  }
  const VulkanApi& vk = device.api();
  VkBufferCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
  info.size = bytes < 16 ? 16 : (bytes + 3) & ~size_t(3);  // never 0, multiple of 4
  // A device buffer may also hold the workgroup counts of an indirect dispatch.
  info.usage = VK_BUFFER_USAGE_TRANSFER_SRC_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT |
               (kind == MemoryKind::kDevice
                    ? VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT
                    : 0);
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  CheckVk(vk.vkCreateBuffer(device.device(), &info, nullptr, &buffer_), "vkCreateBuffer");

  VkMemoryRequirements req{};
  vk.vkGetBufferMemoryRequirements(device.device(), buffer_, &req);
  constexpr VkMemoryPropertyFlags kHost =
      VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  int type = -1;
  if (kind == MemoryKind::kDevice) {
    if (!device.force_staging_buffers()) {
      type = device.FindMemoryType(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | kHost);
    }
    if (type < 0) type = device.FindMemoryType(req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
  } else {
    type = device.FindMemoryType(req.memoryTypeBits, kHost | VK_MEMORY_PROPERTY_HOST_CACHED_BIT);
    if (type < 0) type = device.FindMemoryType(req.memoryTypeBits, kHost);
  }
  if (type < 0) type = device.FindMemoryType(req.memoryTypeBits, 0);
  VkMemoryAllocateInfo alloc{};
  alloc.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
  alloc.allocationSize = req.size;
  alloc.memoryTypeIndex = static_cast<uint32_t>(type);
  const VkResult result = vk.vkAllocateMemory(device.device(), &alloc, nullptr, &memory_);
  if (result != VK_SUCCESS) {
    vk.vkDestroyBuffer(device.device(), buffer_, nullptr);
    throw Error(Error::Category::kDevice, "allocating " + std::to_string(req.size) +
                                              " bytes for buffer '" + what +
                                              "' failed: " + VkResultName(result));
  }
  vk.vkBindBufferMemory(device.device(), buffer_, memory_, 0);
  const bool map = kind == MemoryKind::kStaging || !device.force_staging_buffers();
  if (map && device.FindMemoryType(1u << type, kHost) == type) {
    CheckVk(vk.vkMapMemory(device.device(), memory_, 0, VK_WHOLE_SIZE, 0, &mapped_),
            "vkMapMemory");
  }
}

DeviceBuffer::~DeviceBuffer() {
  const VulkanApi& vk = device_.api();
  if (mapped_) vk.vkUnmapMemory(device_.device(), memory_);
  vk.vkDestroyBuffer(device_.device(), buffer_, nullptr);
  vk.vkFreeMemory(device_.device(), memory_, nullptr);
}

}  // namespace vkslam::engine
