#include "vkslam/engine/vulkan/compute_kernel.h"

#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/engine/vulkan/shader_registry.h"

namespace vkslam::engine {

ComputeKernel::ComputeKernel(VulkanDevice& device, ShaderId shader, Workgroup workgroup,
                             const std::vector<uint32_t>& constants)
    : device_(device), name_(FindShader(shader).name), workgroup_(workgroup) {
  const EmbeddedShader& spirv = FindShader(shader);
  interface_ = ReflectShader(spirv.words, spirv.word_count);
  const auto& b = interface_.storage_buffer_bindings;
  for (uint32_t i = 0; i < b.size(); ++i) {
    if (b[i] != i || interface_.has_other_descriptor_sets) {
      throw Error(Error::Category::kDevice, "shader '" + name_ +
                                                "' must use storage buffers at set 0, bindings "
                                                "0..n-1 without gaps");
    }
  }
  binding_count_ = static_cast<uint32_t>(b.size());
  const uint32_t invocations = workgroup.x * workgroup.y * workgroup.z;
  if (invocations > device.limits().maxComputeWorkGroupInvocations) {
    throw Error(Error::Category::kUnsupported,
                "workgroup of " + std::to_string(invocations) + " invocations exceeds the device "
                "limit " + std::to_string(device.limits().maxComputeWorkGroupInvocations));
  }

  const VulkanApi& vk = device.api();
  const VkDevice dev = device.device();
  try {
    VkShaderModuleCreateInfo module_info{};
    module_info.sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO;
    module_info.codeSize = spirv.word_count * sizeof(uint32_t);
    module_info.pCode = spirv.words;
    CheckVk(vk.vkCreateShaderModule(dev, &module_info, nullptr, &module_), "vkCreateShaderModule");

    std::vector<VkDescriptorSetLayoutBinding> bindings(binding_count_);
    for (uint32_t i = 0; i < binding_count_; ++i) {
      bindings[i].binding = i;
      bindings[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
      bindings[i].descriptorCount = 1;
      bindings[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
    }
    VkDescriptorSetLayoutCreateInfo set_info{};
    set_info.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO;
    set_info.bindingCount = binding_count_;
    set_info.pBindings = bindings.data();
    CheckVk(vk.vkCreateDescriptorSetLayout(dev, &set_info, nullptr, &set_layout_),
            "vkCreateDescriptorSetLayout");

    VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, interface_.push_constant_bytes};
    VkPipelineLayoutCreateInfo layout_info{};
    layout_info.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO;
    layout_info.setLayoutCount = 1;
    layout_info.pSetLayouts = &set_layout_;
    layout_info.pushConstantRangeCount = interface_.push_constant_bytes > 0 ? 1 : 0;
    layout_info.pPushConstantRanges = &range;
    CheckVk(vk.vkCreatePipelineLayout(dev, &layout_info, nullptr, &layout_),
            "vkCreatePipelineLayout");

    std::vector<uint32_t> values = {workgroup.x, workgroup.y, workgroup.z};
    values.insert(values.end(), constants.begin(), constants.end());
    std::vector<VkSpecializationMapEntry> entries(values.size());
    for (uint32_t i = 0; i < values.size(); ++i) entries[i] = {i, i * 4u, 4u};
    VkSpecializationInfo spec{static_cast<uint32_t>(entries.size()), entries.data(),
                              values.size() * sizeof(uint32_t), values.data()};
    VkComputePipelineCreateInfo pipeline_info{};
    pipeline_info.sType = VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO;
    pipeline_info.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    pipeline_info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    pipeline_info.stage.module = module_;
    pipeline_info.stage.pName = "main";
    pipeline_info.stage.pSpecializationInfo = &spec;
    pipeline_info.layout = layout_;
    CheckVk(vk.vkCreateComputePipelines(dev, device.pipeline_cache(), 1, &pipeline_info, nullptr,
                                        &pipeline_),
            ("vkCreateComputePipelines for shader '" + name_ + "'").c_str());
  } catch (...) {
    Release();
    throw;
  }
}

ComputeKernel::~ComputeKernel() { Release(); }

void ComputeKernel::Release() {
  const VulkanApi& vk = device_.api();
  const VkDevice dev = device_.device();
  if (pipeline_) vk.vkDestroyPipeline(dev, pipeline_, nullptr);
  if (layout_) vk.vkDestroyPipelineLayout(dev, layout_, nullptr);
  if (set_layout_) vk.vkDestroyDescriptorSetLayout(dev, set_layout_, nullptr);
  if (module_) vk.vkDestroyShaderModule(dev, module_, nullptr);
  pipeline_ = VK_NULL_HANDLE;
  layout_ = VK_NULL_HANDLE;
  set_layout_ = VK_NULL_HANDLE;
  module_ = VK_NULL_HANDLE;
}

void ComputeKernel::CheckInterface(uint32_t binding_count, uint32_t push_bytes) const {
  if (binding_count != binding_count_ || push_bytes != interface_.push_constant_bytes) {
    throw Error(Error::Category::kDevice,
                "kernel '" + name_ + "' interface mismatch: host declares " +
                    std::to_string(binding_count) + " buffers and " + std::to_string(push_bytes) +
                    " push-constant bytes, SPIR-V has " + std::to_string(binding_count_) +
                    " buffers and " + std::to_string(interface_.push_constant_bytes) + " bytes");
  }
}

}  // namespace vkslam::engine
