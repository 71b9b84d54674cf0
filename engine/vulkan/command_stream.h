// Internal: records many dispatches and transfers into one command buffer, submits once and
// waits on a fence. The engine inserts barriers from the access each dispatch declares, so a
// kernel author never writes one: a buffer written earlier in the stream is made visible before
// it is read or written again, and a buffer read earlier is not overwritten before the read
// completes. Timestamps around the whole stream give the device time of the submit.
//
// Typical kernel code:
//   CommandStream stream(device);
//   stream.Upload(depth_buffer, depth.data(), bytes);
//   stream.Dispatch(kernel, {{&depth_buffer, Access::kRead}, {&out, Access::kWrite}}, push,
//                   GroupsFor(width, kernel.workgroup().x), GroupsFor(height, ...));
//   stream.Download(out, [&](const void* data) { ... copy into the result ... });
//   stream.Submit();
#pragma once

#include <functional>
#include <initializer_list>
#include <memory>
#include <set>
#include <vector>

#include "vkslam/engine/vulkan/compute_kernel.h"
#include "vkslam/engine/vulkan/device_buffer.h"

namespace vkslam::engine {

enum class Access { kRead, kWrite, kReadWrite };

struct BufferAccess {
  const DeviceBuffer* buffer;
  Access access;
};

inline uint32_t GroupsFor(uint32_t items, uint32_t group_size) {
  return (items + group_size - 1) / group_size;
}

class CommandStream {
 public:
  explicit CommandStream(VulkanDevice& device);
  ~CommandStream();
  CommandStream(const CommandStream&) = delete;
  CommandStream& operator=(const CommandStream&) = delete;

  // Copies `bytes` from host memory into `dst` (through a staging buffer when `dst` is not
  // host-visible). The host memory may be reused as soon as this returns.
  void Upload(const DeviceBuffer& dst, const void* src, size_t bytes);

  // Binds `buffers` to bindings 0..n-1 in order, pushes `push`, dispatches the groups.
  template <typename Push>
  void Dispatch(const ComputeKernel& kernel, std::initializer_list<BufferAccess> buffers,
                const Push& push, uint32_t groups_x, uint32_t groups_y = 1,
                uint32_t groups_z = 1) {
    DispatchRaw(kernel, buffers, &push, sizeof(Push), groups_x, groups_y, groups_z);
  }
  void DispatchRaw(const ComputeKernel& kernel, std::initializer_list<BufferAccess> buffers,
                   const void* push, size_t push_bytes, uint32_t groups_x, uint32_t groups_y,
                   uint32_t groups_z);

  // As Dispatch, with the workgroup counts (three uint32: x, y, z) read by the device from
  // `groups` at byte `offset` when the dispatch runs: an earlier kernel in the stream sizes the
  // work, and no round trip to the host is needed. The counts must be within the device's
  // maxComputeWorkGroupCount (the kernel that writes them folds large counts into y).
  template <typename Push>
  void DispatchIndirect(const ComputeKernel& kernel, std::initializer_list<BufferAccess> buffers,
                        const Push& push, const DeviceBuffer& groups, size_t offset) {
    DispatchIndirectRaw(kernel, buffers, &push, sizeof(Push), groups, offset);
  }
  void DispatchIndirectRaw(const ComputeKernel& kernel,
                           std::initializer_list<BufferAccess> buffers, const void* push,
                           size_t push_bytes, const DeviceBuffer& groups, size_t offset);

  // After Submit's fence wait, `consume` receives a host pointer to the first `bytes` of `src`
  // as they were at this point in the stream.
  void Download(const DeviceBuffer& src, size_t bytes, std::function<void(const void*)> consume);
  void Download(const DeviceBuffer& src, void* dst, size_t bytes);

  // Submits everything recorded, waits, runs the downloads. Returns the device time in ms
  // (timestamps), or -1 when the device has none. The stream may be used again afterwards.
  double Submit();

 private:
  void Begin();
  void Hazard(const DeviceBuffer& buffer, bool writes);
  // Everything of a dispatch but the dispatch command itself: checks, descriptors, barriers,
  // pipeline and push constants.
  void BindForDispatch(const ComputeKernel& kernel, std::initializer_list<BufferAccess> buffers,
                       const void* push, size_t push_bytes);

  VulkanDevice& device_;
  const VulkanApi& vk_;
  VkCommandBuffer commands_ = VK_NULL_HANDLE;
  VkFence fence_ = VK_NULL_HANDLE;
  VkQueryPool timestamps_ = VK_NULL_HANDLE;
  std::vector<VkDescriptorPool> pools_;
  uint32_t sets_in_last_pool_ = 0;
  bool recording_ = false;
  bool recorded_work_ = false;  // a dispatch, copy or download is recorded since the last submit
  std::set<VkBuffer> pending_writes_;  // written since the last barrier
  std::set<VkBuffer> pending_reads_;   // read since the last barrier
  std::vector<std::unique_ptr<DeviceBuffer>> staging_;
  struct PendingDownload {
    const void* host;
    std::function<void(const void*)> consume;
  };
  std::vector<PendingDownload> downloads_;
};

}  // namespace vkslam::engine
