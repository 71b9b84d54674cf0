#include "vkslam/engine/vulkan/vulkan_device.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>

#include "vkslam/engine/vulkan/compute_kernel.h"
#include "vkslam/engine/vulkan/device_buffer.h"
#include "vkslam/engine/error.h"

namespace vkslam::engine {
namespace {

std::string VersionString(uint32_t v) {
  return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) +
         "." + std::to_string(VK_API_VERSION_PATCH(v));
}

const char* TypeName(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

// Higher is preferred: real GPUs first, CPU implementations last.
int TypeRank(const std::string& type) {
  if (type == "discrete") return 4;
  if (type == "integrated") return 3;
  if (type == "virtual") return 2;
  if (type == "cpu") return 1;
  return 0;
}

VKAPI_ATTR VkBool32 VKAPI_CALL OnValidationMessage(
    VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT,
    const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  if (severity >= VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT) {
    static_cast<VulkanDevice*>(user)->AddValidationMessage(data->pMessage ? data->pMessage : "");
  }
  return VK_FALSE;
}

struct Candidate {
  VkPhysicalDevice handle;
  DeviceInfo info;
  VkPhysicalDeviceType type;
  uint32_t compute_family;
};

// Fills DeviceInfo for every physical device of `instance`.
std::vector<Candidate> Describe(const VulkanApi& api, VkInstance instance) {
  uint32_t count = 0;
  CheckVk(api.vkEnumeratePhysicalDevices(instance, &count, nullptr), "vkEnumeratePhysicalDevices");
  std::vector<VkPhysicalDevice> devices(count);
  CheckVk(api.vkEnumeratePhysicalDevices(instance, &count, devices.data()),
          "vkEnumeratePhysicalDevices");
  std::vector<Candidate> out;
  for (uint32_t i = 0; i < count; ++i) {
    VkPhysicalDeviceProperties props{};
    api.vkGetPhysicalDeviceProperties(devices[i], &props);
    Candidate c{devices[i], {}, props.deviceType, 0};
    c.info.index = static_cast<int>(i);
    c.info.name = props.deviceName;
    c.info.type = TypeName(props.deviceType);
    c.info.api_version = VersionString(props.apiVersion);
    c.info.max_storage_buffer_range = props.limits.maxStorageBufferRange;

    VkPhysicalDeviceSubgroupProperties subgroup{};
    subgroup.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES;
    VkPhysicalDeviceDriverProperties driver{};
    driver.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES;
    VkPhysicalDeviceProperties2 props2{};
    props2.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2;
    props2.pNext = &subgroup;
    const bool is_1_1 = props.apiVersion >= VK_API_VERSION_1_1;
    if (props.apiVersion >= VK_API_VERSION_1_2) subgroup.pNext = &driver;
    if (is_1_1) api.vkGetPhysicalDeviceProperties2(devices[i], &props2);
    c.info.subgroup_size = is_1_1 ? subgroup.subgroupSize : 0;
    c.info.driver = driver.driverName[0] ? std::string(driver.driverName) + " " + driver.driverInfo
                                         : VersionString(props.driverVersion);

    uint32_t family_count = 0;
    api.vkGetPhysicalDeviceQueueFamilyProperties(devices[i], &family_count, nullptr);
    std::vector<VkQueueFamilyProperties> families(family_count);
    api.vkGetPhysicalDeviceQueueFamilyProperties(devices[i], &family_count, families.data());
    for (uint32_t f = 0; f < family_count; ++f) {
      if (families[f].queueFlags & VK_QUEUE_COMPUTE_BIT) {
        c.info.has_compute_queue = true;
        c.compute_family = f;
        break;
      }
    }
    if (!is_1_1) {
      c.info.unusable_reason = "Vulkan " + c.info.api_version + " < 1.1";
    } else if (!c.info.has_compute_queue) {
      c.info.unusable_reason = "no compute queue";
    }
    c.info.usable = c.info.unusable_reason.empty();
    out.push_back(c);
  }
  return out;
}

VkInstance CreateInstance(const VulkanApi& api, bool validation, std::string* why) {
  uint32_t loader_version = VK_API_VERSION_1_0;
  api.vkEnumerateInstanceVersion(&loader_version);
  if (loader_version < VK_API_VERSION_1_1) {
    *why = "Vulkan loader version " + VersionString(loader_version) + " < 1.1";
    return VK_NULL_HANDLE;
  }
  VkApplicationInfo app{};
  app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
  app.pApplicationName = "vkslam";
  app.pEngineName = "vkslam";
  app.apiVersion = std::min<uint32_t>(loader_version, VK_API_VERSION_1_3);

  std::vector<const char*> layers;
  std::vector<const char*> extensions;
  if (validation) {
    uint32_t n = 0;
    api.vkEnumerateInstanceLayerProperties(&n, nullptr);
    std::vector<VkLayerProperties> available(n);
    api.vkEnumerateInstanceLayerProperties(&n, available.data());
    const bool found = std::any_of(available.begin(), available.end(), [](const auto& l) {
      return std::strcmp(l.layerName, "VK_LAYER_KHRONOS_validation") == 0;
    });
    if (!found) {
      throw Error(Error::Category::kDevice,
                  "validation requested but VK_LAYER_KHRONOS_validation is not installed "
                  "(Debian: apt-get install vulkan-validationlayers)");
    }
    layers.push_back("VK_LAYER_KHRONOS_validation");
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  }
  VkInstanceCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
  info.pApplicationInfo = &app;
  info.enabledLayerCount = static_cast<uint32_t>(layers.size());
  info.ppEnabledLayerNames = layers.data();
  info.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  info.ppEnabledExtensionNames = extensions.data();
  VkInstance instance = VK_NULL_HANDLE;
  const VkResult result = api.vkCreateInstance(&info, nullptr, &instance);
  if (result != VK_SUCCESS) {
    *why = std::string("vkCreateInstance failed: ") + VkResultName(result) +
           (result == VK_ERROR_INCOMPATIBLE_DRIVER ? " (no Vulkan ICD installed; Debian: "
                                                     "apt-get install mesa-vulkan-drivers)"
                                                   : "");
    return VK_NULL_HANDLE;
  }
  return instance;
}

bool EnvFlag(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && v[0] != '\0' && std::strcmp(v, "0") != 0;
}

// "0 'llvmpipe' (cpu), 1 'X' (discrete)": the indices a caller may pass.
std::string DeviceList(const std::vector<DeviceInfo>& devices) {
  std::string list;
  for (const DeviceInfo& d : devices) {
    list +=
        (list.empty() ? "" : ", ") + std::to_string(d.index) + " '" + d.name + "' (" + d.type + ")";
  }
  return list;
}

}  // namespace

int ParseDeviceIndex(const std::string& text, const std::string& origin, size_t device_count) {
  const std::string valid = device_count == 0
                                ? "there is no Vulkan device"
                                : "valid indices are 0 to " + std::to_string(device_count - 1);
  const bool digits =
      !text.empty() && text.size() <= 9 &&
      std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
  const long value = digits ? std::stol(text) : -1;
  if (!digits || value >= long(device_count)) {
    ThrowInvalidArgument(origin + " = '" + text + "' is not a Vulkan device index: it must be a " +
                         "whole non-negative decimal number; " + valid);
  }
  return int(value);
}

int ChooseDevice(const std::vector<DeviceInfo>& devices, int forced, bool accept_cpu_device) {
  if (forced >= 0) {
    if (forced >= int(devices.size())) {
      ThrowInvalidArgument("device index " + std::to_string(forced) +
                           " out of range: " + std::to_string(devices.size()) +
                           " Vulkan device(s): " + DeviceList(devices));
    }
    const DeviceInfo& d = devices[forced];
    if (!d.usable) {
      throw Error(Error::Category::kDevice, "Vulkan device " + std::to_string(forced) + " '" +
                                                d.name + "' is not usable: " + d.unusable_reason);
    }
    return forced;
  }
  int chosen = -1;
  std::string unusable;
  std::vector<const DeviceInfo*> cpu_devices;
  for (size_t i = 0; i < devices.size(); ++i) {
    const DeviceInfo& d = devices[i];
    if (!d.usable) {
      unusable += " '" + d.name + "': " + d.unusable_reason + ";";
    } else if (d.type == "cpu" && !accept_cpu_device) {
      cpu_devices.push_back(&d);
    } else if (chosen < 0 || TypeRank(d.type) > TypeRank(devices[chosen].type)) {
      chosen = int(i);
    }
  }
  if (chosen >= 0) return chosen;
  if (!cpu_devices.empty()) {
    std::string names;
    for (const DeviceInfo* d : cpu_devices) names += (names.empty() ? "" : ", ") + d->name;
    const bool one = cpu_devices.size() == 1 && unusable.empty();
    throw Error(
        Error::Category::kDevice,
        std::string(one ? "the only Vulkan device, " : "no Vulkan GPU; the usable device(s) ") +
            names + (one ? ", is" : " are") +
            " a CPU implementation (slower than the CPU backend on the same cores); "
            "VKSLAM_BACKEND=vulkan uses it" +
            (unusable.empty() ? "" : "; not usable:" + unusable));
  }
  throw Error(Error::Category::kDevice, "no usable Vulkan device:" + unusable);
}

std::vector<DeviceInfo> VulkanDevice::Enumerate(std::string* why) {
  VulkanApi api;
  if (!api.LoadGlobal(why)) return {};
  VkInstance instance = CreateInstance(api, false, why);
  if (instance == VK_NULL_HANDLE) return {};
  std::vector<DeviceInfo> out;
  try {
    api.LoadInstance(instance);
    for (const Candidate& c : Describe(api, instance)) out.push_back(c.info);
  } catch (const Error& e) {
    *why = e.what();
  }
  if (api.vkDestroyInstance) api.vkDestroyInstance(instance, nullptr);
  if (out.empty() && why->empty()) *why = "no Vulkan physical device (no ICD reports a device)";
  return out;
}

VulkanDevice::VulkanDevice(const ContextOptions& options, bool accept_cpu_device) {
  std::string why;
  force_staging_ = options.force_staging_buffers;
  if (!api_.LoadGlobal(&why)) throw Error(Error::Category::kDevice, why);
  const bool validation = options.enable_validation || EnvFlag("VKSLAM_VALIDATION");
  instance_ = CreateInstance(api_, validation, &why);
  if (instance_ == VK_NULL_HANDLE) throw Error(Error::Category::kDevice, why);
  try {
    api_.LoadInstance(instance_);
    if (validation && api_.vkCreateDebugUtilsMessengerEXT) {
      VkDebugUtilsMessengerCreateInfoEXT m{};
      m.sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT;
      m.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                          VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
      m.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                      VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                      VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
      m.pfnUserCallback = OnValidationMessage;
      m.pUserData = this;
      CheckVk(api_.vkCreateDebugUtilsMessengerEXT(instance_, &m, nullptr, &messenger_),
              "vkCreateDebugUtilsMessengerEXT");
    }

    std::vector<Candidate> candidates = Describe(api_, instance_);
    if (candidates.empty()) {
      throw Error(Error::Category::kDevice,
                  "no Vulkan physical device (no ICD reports a device; Debian: apt-get install "
                  "mesa-vulkan-drivers for lavapipe)");
    }
    std::vector<DeviceInfo> infos;
    for (const Candidate& c : candidates) infos.push_back(c.info);
    int forced = options.device_index;
    if (forced < -1) {
      ThrowInvalidArgument("ContextOptions::device_index = " + std::to_string(forced) +
                           " must be -1 (choose by type) or a device index");
    }
    if (const char* env = std::getenv("VKSLAM_DEVICE"); env != nullptr && env[0] != '\0') {
      forced = ParseDeviceIndex(env, "VKSLAM_DEVICE", candidates.size());
    }
    const Candidate* chosen = &candidates[ChooseDevice(infos, forced, accept_cpu_device)];
    info_ = chosen->info;
    physical_device_ = chosen->handle;
    queue_family_ = chosen->compute_family;

    VkPhysicalDeviceProperties props{};
    api_.vkGetPhysicalDeviceProperties(physical_device_, &props);
    limits_ = props.limits;
    api_.vkGetPhysicalDeviceMemoryProperties(physical_device_, &memory_properties_);
    uint32_t family_count = 0;
    api_.vkGetPhysicalDeviceQueueFamilyProperties(physical_device_, &family_count, nullptr);
    std::vector<VkQueueFamilyProperties> families(family_count);
    api_.vkGetPhysicalDeviceQueueFamilyProperties(physical_device_, &family_count,
                                                  families.data());
    if (families[queue_family_].timestampValidBits > 0 && limits_.timestampPeriod > 0) {
      timestamp_period_ns_ = limits_.timestampPeriod;
    }

    const float priority = 1.0f;
    VkDeviceQueueCreateInfo queue_info{};
    queue_info.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO;
    queue_info.queueFamilyIndex = queue_family_;
    queue_info.queueCount = 1;
    queue_info.pQueuePriorities = &priority;
    VkDeviceCreateInfo device_info{};
    device_info.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO;
    device_info.queueCreateInfoCount = 1;
    device_info.pQueueCreateInfos = &queue_info;
    CheckVk(api_.vkCreateDevice(physical_device_, &device_info, nullptr, &device_),
            "vkCreateDevice");
    api_.vkGetDeviceQueue(device_, queue_family_, 0, &queue_);

    VkCommandPoolCreateInfo pool_info{};
    pool_info.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
    pool_info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pool_info.queueFamilyIndex = queue_family_;
    CheckVk(api_.vkCreateCommandPool(device_, &pool_info, nullptr, &command_pool_),
            "vkCreateCommandPool");
    VkPipelineCacheCreateInfo cache_info{};
    cache_info.sType = VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO;
    CheckVk(api_.vkCreatePipelineCache(device_, &cache_info, nullptr, &pipeline_cache_),
            "vkCreatePipelineCache");
  } catch (...) {
    Release();
    throw;
  }
}

VulkanDevice::~VulkanDevice() { Release(); }

void VulkanDevice::Release() {
  workspaces_.clear();
  kernels_.clear();
  if (device_ != VK_NULL_HANDLE) {
    api_.vkDeviceWaitIdle(device_);
    if (pipeline_cache_) api_.vkDestroyPipelineCache(device_, pipeline_cache_, nullptr);
    if (command_pool_) api_.vkDestroyCommandPool(device_, command_pool_, nullptr);
    api_.vkDestroyDevice(device_, nullptr);
    device_ = VK_NULL_HANDLE;
  }
  if (messenger_ != VK_NULL_HANDLE) {
    api_.vkDestroyDebugUtilsMessengerEXT(instance_, messenger_, nullptr);
    messenger_ = VK_NULL_HANDLE;
  }
  if (instance_ != VK_NULL_HANDLE) {
    api_.vkDestroyInstance(instance_, nullptr);
    instance_ = VK_NULL_HANDLE;
  }
}

int VulkanDevice::FindMemoryType(uint32_t type_bits, VkMemoryPropertyFlags wanted) const {
  for (uint32_t i = 0; i < memory_properties_.memoryTypeCount; ++i) {
    if ((type_bits & (1u << i)) &&
        (memory_properties_.memoryTypes[i].propertyFlags & wanted) == wanted) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

Workgroup VulkanDevice::ImageWorkgroup() const {
  Workgroup w;
  w.x = std::clamp<uint32_t>(info_.subgroup_size, 8, 32);
  const uint32_t total = info_.type == "cpu" ? 64 : 128;
  w.y = std::max<uint32_t>(1, total / w.x);
  return w;
}

const ComputeKernel& VulkanDevice::Kernel(ShaderId shader, uint32_t binding_count,
                                          uint32_t push_bytes, Workgroup workgroup,
                                          const std::vector<uint32_t>& constants) {
  KernelKey key{shader, workgroup, constants};
  auto it = kernels_.find(key);
  if (it == kernels_.end()) {
    auto kernel = std::make_unique<ComputeKernel>(*this, shader, workgroup, constants);
    it = kernels_.emplace(std::move(key), std::move(kernel)).first;
  }
  it->second->CheckInterface(binding_count, push_bytes);
  return *it->second;
}

DeviceBuffer& VulkanDevice::Workspace(const std::string& name, size_t bytes) {
  std::unique_ptr<DeviceBuffer>& slot = workspaces_[name];
  if (!slot || slot->bytes() < bytes) {
    slot.reset();  // release the old one before allocating the larger one
    slot = std::make_unique<DeviceBuffer>(*this, bytes, name);
  }
  return *slot;
}

std::vector<std::string> VulkanDevice::validation_messages() const {
  std::lock_guard<std::mutex> lock(messages_mutex_);
  return validation_messages_;
}

void VulkanDevice::AddValidationMessage(const std::string& message) {
  std::lock_guard<std::mutex> lock(messages_mutex_);
  validation_messages_.push_back(message);
}

}  // namespace vkslam::engine
