#include "vkslam/engine/vulkan/command_stream.h"

#include <cstring>

#include "vkslam/engine/error.h"

namespace vkslam::engine {
namespace {

constexpr uint32_t kSetsPerPool = 64;
constexpr uint32_t kMaxBindingsPerSet = 16;
constexpr uint64_t kFenceTimeoutNs = 120ull * 1000 * 1000 * 1000;

}  // namespace

CommandStream::CommandStream(VulkanDevice& device) : device_(device), vk_(device.api()) {
  VkCommandBufferAllocateInfo alloc{};
  alloc.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
  alloc.commandPool = device.command_pool();
  alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  alloc.commandBufferCount = 1;
  CheckVk(vk_.vkAllocateCommandBuffers(device.device(), &alloc, &commands_),
          "vkAllocateCommandBuffers");
  VkFenceCreateInfo fence_info{};
  fence_info.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
  CheckVk(vk_.vkCreateFence(device.device(), &fence_info, nullptr, &fence_), "vkCreateFence");
  if (device.has_timestamps()) {
    VkQueryPoolCreateInfo query_info{};
    query_info.sType = VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO;
    query_info.queryType = VK_QUERY_TYPE_TIMESTAMP;
    query_info.queryCount = 2;
    CheckVk(vk_.vkCreateQueryPool(device.device(), &query_info, nullptr, &timestamps_),
            "vkCreateQueryPool");
  }
}

CommandStream::~CommandStream() {
  const VkDevice dev = device_.device();
  if (recording_) vk_.vkEndCommandBuffer(commands_);
  for (VkDescriptorPool pool : pools_) vk_.vkDestroyDescriptorPool(dev, pool, nullptr);
  if (timestamps_) vk_.vkDestroyQueryPool(dev, timestamps_, nullptr);
  vk_.vkDestroyFence(dev, fence_, nullptr);
  vk_.vkFreeCommandBuffers(dev, device_.command_pool(), 1, &commands_);
}

void CommandStream::Begin() {
  if (recording_) return;
  VkCommandBufferBeginInfo begin{};
  begin.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  CheckVk(vk_.vkBeginCommandBuffer(commands_, &begin), "vkBeginCommandBuffer");
  if (timestamps_) {
    vk_.vkCmdResetQueryPool(commands_, timestamps_, 0, 2);
    vk_.vkCmdWriteTimestamp(commands_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, timestamps_, 0);
  }
  recording_ = true;
}

void CommandStream::Hazard(const DeviceBuffer& buffer, bool writes) {
  const VkBuffer b = buffer.handle();
  if (pending_writes_.count(b) || (writes && pending_reads_.count(b))) {
    // One global memory barrier covers every buffer written so far, so the sets restart.
    VkMemoryBarrier barrier{};
    barrier.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
    barrier.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    barrier.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT |
                            VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT |
                            VK_ACCESS_INDIRECT_COMMAND_READ_BIT;
    const VkPipelineStageFlags src_stages =
        VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
    // An indirect dispatch reads its workgroup counts in the draw-indirect stage.
    const VkPipelineStageFlags dst_stages = src_stages | VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT;
    vk_.vkCmdPipelineBarrier(commands_, src_stages, dst_stages, 0, 1, &barrier, 0, nullptr, 0,
                             nullptr);
    pending_writes_.clear();
    pending_reads_.clear();
  }
}

void CommandStream::Upload(const DeviceBuffer& dst, const void* src, size_t bytes) {
  if (bytes > dst.bytes()) {
    throw Error(Error::Category::kInvalidArgument,
                "upload of " + std::to_string(bytes) + " bytes into buffer '" + dst.what() +
                    "' of " + std::to_string(dst.bytes()) + " bytes");
  }
  Begin();
  if (dst.mapped() != nullptr && !recorded_work_) {
    // Nothing recorded so far touches device memory: the host write is visible at submit.
    std::memcpy(dst.mapped(), src, bytes);
    return;
  }
  staging_.push_back(std::make_unique<DeviceBuffer>(device_, bytes, dst.what() + " (staging)",
                                                    MemoryKind::kStaging));
  std::memcpy(staging_.back()->mapped(), src, bytes);
  recorded_work_ = true;
  Hazard(dst, true);
  VkBufferCopy region{0, 0, bytes};
  vk_.vkCmdCopyBuffer(commands_, staging_.back()->handle(), dst.handle(), 1, &region);
  pending_writes_.insert(dst.handle());
}

void CommandStream::DispatchRaw(const ComputeKernel& kernel,
                                std::initializer_list<BufferAccess> buffers, const void* push,
                                size_t push_bytes, uint32_t groups_x, uint32_t groups_y,
                                uint32_t groups_z) {
  const uint32_t* max_groups = device_.limits().maxComputeWorkGroupCount;
  if (groups_x > max_groups[0] || groups_y > max_groups[1] || groups_z > max_groups[2]) {
    throw Error(Error::Category::kUnsupported,
                "dispatch of kernel '" + kernel.name() + "' needs " + std::to_string(groups_x) +
                    "x" + std::to_string(groups_y) + "x" + std::to_string(groups_z) +
                    " workgroups, over the device limit");
  }
  BindForDispatch(kernel, buffers, push, push_bytes);
  vk_.vkCmdDispatch(commands_, groups_x, groups_y, groups_z);
}

void CommandStream::DispatchIndirectRaw(const ComputeKernel& kernel,
                                        std::initializer_list<BufferAccess> buffers,
                                        const void* push, size_t push_bytes,
                                        const DeviceBuffer& groups, size_t offset) {
  if (offset % 4 != 0 || offset + 3 * sizeof(uint32_t) > groups.bytes()) {
    throw Error(Error::Category::kInvalidArgument,
                "indirect dispatch of kernel '" + kernel.name() +
                    "': the workgroup counts at byte " + std::to_string(offset) +
                    " do not fit buffer '" + groups.what() + "' of " +
                    std::to_string(groups.bytes()) + " bytes (or are not 4-byte aligned)");
  }
  Begin();
  Hazard(groups, false);  // the counts' writer before this read
  BindForDispatch(kernel, buffers, push, push_bytes);
  pending_reads_.insert(groups.handle());
  vk_.vkCmdDispatchIndirect(commands_, groups.handle(), offset);
}

void CommandStream::BindForDispatch(const ComputeKernel& kernel,
                                    std::initializer_list<BufferAccess> buffers, const void* push,
                                    size_t push_bytes) {
  kernel.CheckInterface(static_cast<uint32_t>(buffers.size()), static_cast<uint32_t>(push_bytes));
  if (buffers.size() > kMaxBindingsPerSet) {
    throw Error(Error::Category::kUnsupported, "kernel '" + kernel.name() + "' binds too many buffers");
  }
  Begin();
  recorded_work_ = true;
  const VkDevice dev = device_.device();
  if (pools_.empty() || sets_in_last_pool_ == kSetsPerPool) {
    VkDescriptorPoolSize size{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kSetsPerPool * kMaxBindingsPerSet};
    VkDescriptorPoolCreateInfo pool_info{};
    pool_info.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO;
    pool_info.maxSets = kSetsPerPool;
    pool_info.poolSizeCount = 1;
    pool_info.pPoolSizes = &size;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    CheckVk(vk_.vkCreateDescriptorPool(dev, &pool_info, nullptr, &pool), "vkCreateDescriptorPool");
    pools_.push_back(pool);
    sets_in_last_pool_ = 0;
  }
  VkDescriptorSetLayout layout = kernel.set_layout();
  VkDescriptorSetAllocateInfo set_alloc{};
  set_alloc.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO;
  set_alloc.descriptorPool = pools_.back();
  set_alloc.descriptorSetCount = 1;
  set_alloc.pSetLayouts = &layout;
  VkDescriptorSet set = VK_NULL_HANDLE;
  CheckVk(vk_.vkAllocateDescriptorSets(dev, &set_alloc, &set), "vkAllocateDescriptorSets");
  ++sets_in_last_pool_;

  VkDescriptorBufferInfo infos[kMaxBindingsPerSet];
  VkWriteDescriptorSet writes[kMaxBindingsPerSet];
  uint32_t i = 0;
  for (const BufferAccess& b : buffers) {
    Hazard(*b.buffer, b.access != Access::kRead);
    infos[i] = {b.buffer->handle(), 0, VK_WHOLE_SIZE};
    writes[i] = {};
    writes[i].sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET;
    writes[i].dstSet = set;
    writes[i].dstBinding = i;
    writes[i].descriptorCount = 1;
    writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes[i].pBufferInfo = &infos[i];
    ++i;
  }
  vk_.vkUpdateDescriptorSets(dev, i, writes, 0, nullptr);
  for (const BufferAccess& b : buffers) {
    if (b.access != Access::kWrite) pending_reads_.insert(b.buffer->handle());
    if (b.access != Access::kRead) pending_writes_.insert(b.buffer->handle());
  }
  vk_.vkCmdBindPipeline(commands_, VK_PIPELINE_BIND_POINT_COMPUTE, kernel.pipeline());
  vk_.vkCmdBindDescriptorSets(commands_, VK_PIPELINE_BIND_POINT_COMPUTE, kernel.layout(), 0, 1,
                              &set, 0, nullptr);
  if (push_bytes > 0) {
    vk_.vkCmdPushConstants(commands_, kernel.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0,
                           static_cast<uint32_t>(push_bytes), push);
  }
}

void CommandStream::Download(const DeviceBuffer& src, size_t bytes,
                             std::function<void(const void*)> consume) {
  if (bytes > src.bytes()) {
    throw Error(Error::Category::kInvalidArgument,
                "download of " + std::to_string(bytes) + " bytes from buffer '" + src.what() +
                    "' of " + std::to_string(src.bytes()) + " bytes");
  }
  Begin();
  recorded_work_ = true;
  if (src.mapped() != nullptr) {
    // Read after the fence; the final host barrier in Submit makes the writes visible. A later
    // write to the same buffer in this stream would clobber it, so mark it as read.
    pending_reads_.insert(src.handle());
    downloads_.push_back({src.mapped(), std::move(consume)});
    return;
  }
  staging_.push_back(std::make_unique<DeviceBuffer>(device_, bytes, src.what() + " (readback)",
                                                    MemoryKind::kStaging));
  Hazard(src, false);
  VkBufferCopy region{0, 0, bytes};
  vk_.vkCmdCopyBuffer(commands_, src.handle(), staging_.back()->handle(), 1, &region);
  pending_reads_.insert(src.handle());
  pending_writes_.insert(staging_.back()->handle());
  downloads_.push_back({staging_.back()->mapped(), std::move(consume)});
}

void CommandStream::Download(const DeviceBuffer& src, void* dst, size_t bytes) {
  Download(src, bytes, [dst, bytes](const void* data) { std::memcpy(dst, data, bytes); });
}

double CommandStream::Submit() {
  Begin();
  if (!downloads_.empty()) {
    VkMemoryBarrier barrier{};
    barrier.sType = VK_STRUCTURE_TYPE_MEMORY_BARRIER;
    barrier.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    barrier.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vk_.vkCmdPipelineBarrier(commands_,
                             VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                             VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &barrier, 0, nullptr, 0, nullptr);
  }
  if (timestamps_) {
    vk_.vkCmdWriteTimestamp(commands_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, timestamps_, 1);
  }
  CheckVk(vk_.vkEndCommandBuffer(commands_), "vkEndCommandBuffer");
  recording_ = false;

  VkSubmitInfo submit{};
  submit.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &commands_;
  const VkDevice dev = device_.device();
  CheckVk(vk_.vkQueueSubmit(device_.queue(), 1, &submit, fence_), "vkQueueSubmit");
  const VkResult waited = vk_.vkWaitForFences(dev, 1, &fence_, VK_TRUE, kFenceTimeoutNs);
  if (waited == VK_TIMEOUT) {
    throw Error(Error::Category::kDevice, "device did not finish a submit within 120 s");
  }
  CheckVk(waited, "vkWaitForFences");
  CheckVk(vk_.vkResetFences(dev, 1, &fence_), "vkResetFences");

  double device_ms = -1.0;
  if (timestamps_) {
    uint64_t ticks[2] = {0, 0};
    if (vk_.vkGetQueryPoolResults(dev, timestamps_, 0, 2, sizeof(ticks), ticks, sizeof(uint64_t),
                                  VK_QUERY_RESULT_64_BIT) == VK_SUCCESS) {
      device_ms = double(ticks[1] - ticks[0]) * device_.timestamp_period_ns() * 1e-6;
    }
  }
  device_.last_device_time_ms = device_ms;
  ++device_.submit_count;
  if (device_ms > 0.0) device_.device_time_total_ms += device_ms;

  std::vector<PendingDownload> downloads;
  downloads.swap(downloads_);
  for (const PendingDownload& d : downloads) d.consume(d.host);
  staging_.clear();
  recorded_work_ = false;
  pending_writes_.clear();
  pending_reads_.clear();
  for (VkDescriptorPool pool : pools_) vk_.vkDestroyDescriptorPool(dev, pool, nullptr);
  pools_.clear();
  CheckVk(vk_.vkResetCommandBuffer(commands_, 0), "vkResetCommandBuffer");
  return device_ms;
}

}  // namespace vkslam::engine
