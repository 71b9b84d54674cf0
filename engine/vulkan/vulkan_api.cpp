#include "vkslam/engine/vulkan/vulkan_api.h"

#include <dlfcn.h>

#include "vkslam/engine/error.h"

namespace vkslam::engine {

bool VulkanApi::LoadGlobal(std::string* why) {
  // The handle is kept for the life of the process: unloading the loader while any instance
  // could still exist is never safe, and one handle per process costs nothing.
  static void* library = [] {
    void* handle = dlopen("libvulkan.so.1", RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) handle = dlopen("libvulkan.so", RTLD_NOW | RTLD_LOCAL);
    return handle;
  }();
  if (library == nullptr) {
    *why = "no Vulkan loader: libvulkan.so.1 not found (Debian: apt-get install libvulkan1 "
           "mesa-vulkan-drivers)";
    return false;
  }
  vkGetInstanceProcAddr =
      reinterpret_cast<PFN_vkGetInstanceProcAddr>(dlsym(library, "vkGetInstanceProcAddr"));
  if (vkGetInstanceProcAddr == nullptr) {
    *why = "Vulkan loader library has no vkGetInstanceProcAddr";
    return false;
  }
#define VKSLAM_LOAD(name) \
  name = reinterpret_cast<PFN_##name>(vkGetInstanceProcAddr(VK_NULL_HANDLE, #name));
  VKSLAM_VK_GLOBAL_FUNCTIONS(VKSLAM_LOAD)
#undef VKSLAM_LOAD
  if (vkCreateInstance == nullptr || vkEnumerateInstanceLayerProperties == nullptr) {
    *why = "Vulkan loader is missing vkCreateInstance";
    return false;
  }
  if (vkEnumerateInstanceVersion == nullptr) {
    *why = "Vulkan loader only supports Vulkan 1.0; vkslam needs 1.1";
    return false;
  }
  return true;
}

void VulkanApi::LoadInstance(VkInstance instance) {
#define VKSLAM_LOAD(name)                                                                  \
  name = reinterpret_cast<PFN_##name>(vkGetInstanceProcAddr(instance, #name));             \
  if (name == nullptr) throw Error(Error::Category::kDevice, "Vulkan function " #name      \
                                                               " is missing from the loader");
  VKSLAM_VK_INSTANCE_FUNCTIONS(VKSLAM_LOAD)
#undef VKSLAM_LOAD
#define VKSLAM_LOAD_OPTIONAL(name) \
  name = reinterpret_cast<PFN_##name>(vkGetInstanceProcAddr(instance, #name));
  VKSLAM_VK_OPTIONAL_INSTANCE_FUNCTIONS(VKSLAM_LOAD_OPTIONAL)
#undef VKSLAM_LOAD_OPTIONAL
}

const char* VkResultName(VkResult result) {
  switch (result) {
#define VKSLAM_CASE(r) \
  case r: return #r;
    VKSLAM_CASE(VK_SUCCESS)
    VKSLAM_CASE(VK_NOT_READY)
    VKSLAM_CASE(VK_TIMEOUT)
    VKSLAM_CASE(VK_INCOMPLETE)
    VKSLAM_CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
    VKSLAM_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    VKSLAM_CASE(VK_ERROR_INITIALIZATION_FAILED)
    VKSLAM_CASE(VK_ERROR_DEVICE_LOST)
    VKSLAM_CASE(VK_ERROR_MEMORY_MAP_FAILED)
    VKSLAM_CASE(VK_ERROR_LAYER_NOT_PRESENT)
    VKSLAM_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
    VKSLAM_CASE(VK_ERROR_FEATURE_NOT_PRESENT)
    VKSLAM_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    VKSLAM_CASE(VK_ERROR_TOO_MANY_OBJECTS)
    VKSLAM_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
    VKSLAM_CASE(VK_ERROR_FRAGMENTED_POOL)
    VKSLAM_CASE(VK_ERROR_OUT_OF_POOL_MEMORY)
#undef VKSLAM_CASE
    default: return "VkResult (unnamed)";
  }
}

void CheckVk(VkResult result, const char* what) {
  if (result != VK_SUCCESS) {
    throw Error(Error::Category::kDevice,
                std::string(what) + " failed: " + VkResultName(result) + " (" +
                    std::to_string(static_cast<int>(result)) + ")");
  }
}

}  // namespace vkslam::engine
