#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "commands.h"
#include "vkslam/engine/context.h"

namespace vkslam {
namespace tools {
namespace {

void PrintEnvironmentVariable(const char* name) {
  const char* value = std::getenv(name);
  if (value != nullptr) std::printf("note: %s=%s is set\n", name, value);
}

}  // namespace

int RunDevicesCommand() {
  std::string why;
  const std::vector<DeviceInfo> devices = ListVulkanDevices(&why);
  if (devices.empty()) {
    std::printf("No Vulkan device: %s\n", why.empty() ? "the loader reported none" : why.c_str());
  } else {
    std::printf("Vulkan devices (%zu):\n", devices.size());
  }
  for (const DeviceInfo& device : devices) {
    const double storage_mib = double(device.max_storage_buffer_range) / (1024.0 * 1024.0);
    std::printf("  [%d] %s\n", device.index, device.name.c_str());
    std::printf("      type %s, Vulkan %s, driver %s\n", device.type.c_str(),
                device.api_version.c_str(), device.driver.c_str());
    std::printf("      subgroup size %u, max storage buffer %.0f MiB, compute queue %s\n",
                device.subgroup_size, storage_mib, device.has_compute_queue ? "yes" : "no");
    if (device.usable) {
      std::printf("      usable\n");
    } else {
      std::printf("      not usable: %s\n", device.unusable_reason.c_str());
    }
  }

  PrintEnvironmentVariable("VKSLAM_BACKEND");
  PrintEnvironmentVariable("VKSLAM_DEVICE");
  std::fflush(stdout);
  ContextOptions options;
  options.quiet = true;
  const Context context(Backend::kAuto, options);
  std::printf("auto selects: %s on '%s' (%s)\n", EnumName(context.backend()),
              context.device_name().c_str(), context.selection_reason().c_str());
  return 0;
}

}  // namespace tools
}  // namespace vkslam
