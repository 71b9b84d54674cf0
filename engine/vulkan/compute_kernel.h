// Internal: a compute pipeline built from an embedded shader, with its descriptor-set layout
// (storage buffers at set 0, bindings 0..n-1) and push-constant range. The workgroup size is
// fed through specialization constants 0, 1, 2 (local_size_x_id / y_id / z_id in the shader),
// further 32-bit constants through ids 3, 4, ...
#pragma once

#include <string>
#include <vector>

#include "vkslam/engine/vulkan/spirv_reflect.h"
#include "vkslam/shaders/shader_id.h"
#include "vkslam/engine/vulkan/vulkan_device.h"

namespace vkslam::engine {

class ComputeKernel {
 public:
  ComputeKernel(VulkanDevice& device, ShaderId shader, Workgroup workgroup,
                const std::vector<uint32_t>& constants = {});
  ~ComputeKernel();
  ComputeKernel(const ComputeKernel&) = delete;
  ComputeKernel& operator=(const ComputeKernel&) = delete;

  // Throws Error (kDevice) when the caller's view of the interface disagrees with the SPIR-V.
  void CheckInterface(uint32_t binding_count, uint32_t push_bytes) const;

  const std::string& name() const { return name_; }
  Workgroup workgroup() const { return workgroup_; }
  uint32_t binding_count() const { return binding_count_; }
  uint32_t push_bytes() const { return interface_.push_constant_bytes; }
  VkPipeline pipeline() const { return pipeline_; }
  VkPipelineLayout layout() const { return layout_; }
  VkDescriptorSetLayout set_layout() const { return set_layout_; }

 private:
  void Release();  // destroys every handle; safe on a partly constructed kernel

  VulkanDevice& device_;
  std::string name_;
  Workgroup workgroup_;
  ShaderInterface interface_;
  uint32_t binding_count_ = 0;
  VkShaderModule module_ = VK_NULL_HANDLE;
  VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
  VkPipelineLayout layout_ = VK_NULL_HANDLE;
  VkPipeline pipeline_ = VK_NULL_HANDLE;
};

}  // namespace vkslam::engine
