#include "vkslam/engine/context.h"

#include <omp.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <iostream>

#include "vkslam/engine/error.h"
#include "vkslam/engine/vulkan/vulkan_device.h"

namespace vkslam {

const char* BackendName(Backend backend) {
  switch (backend) {
    case Backend::kCpu: return "cpu";
    case Backend::kVulkan: return "vulkan";
    case Backend::kAuto: return "auto";
  }
  return "unknown";
}

Backend ParseBackend(const std::string& text) {
  std::string t = text;
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return std::tolower(c); });
  if (t == "cpu") return Backend::kCpu;
  if (t == "vulkan") return Backend::kVulkan;
  if (t == "auto") return Backend::kAuto;
  throw Error(Error::Category::kInvalidArgument,
              "backend '" + text + "' is not one of cpu, vulkan, auto");
}

Backend BackendFromEnvironment(std::string* origin) {
  const char* env = std::getenv("VKSLAM_BACKEND");
  if (env == nullptr || env[0] == '\0') return Backend::kAuto;
  if (origin != nullptr) *origin = "VKSLAM_BACKEND";
  return ParseBackend(env);
}

std::vector<DeviceInfo> ListVulkanDevices(std::string* why) {
  std::string local;
  return engine::VulkanDevice::Enumerate(why != nullptr ? why : &local);
}

Context::Context(Backend requested, const ContextOptions& options) {
  std::string origin = "requested";
  if (requested == Backend::kAuto) requested = BackendFromEnvironment(&origin);
  if (options.cpu_threads < 0) {
    throw Error(Error::Category::kInvalidArgument,
                "ContextOptions::cpu_threads = " + std::to_string(options.cpu_threads) +
                    " must be >= 0");
  }
  cpu_threads_ = options.cpu_threads > 0 ? options.cpu_threads : omp_get_max_threads();

  if (requested != Backend::kCpu) {
    try {
      vulkan_ = std::make_unique<engine::VulkanDevice>(options);
      backend_ = Backend::kVulkan;
      device_name_ = vulkan_->info().name;
      selection_reason_ = std::string(BackendName(requested)) + " (" + origin + "): Vulkan " +
                          vulkan_->info().type + " device '" + device_name_ + "'";
      if (vulkan_->info().type == "cpu") {
        selection_reason_ += " (a CPU implementation; no GPU device was found)";
      }
    } catch (const Error& e) {
      if (requested == Backend::kVulkan || e.category() != Error::Category::kDevice) throw;
      backend_ = Backend::kCpu;
      selection_reason_ = std::string("auto (") + origin + "): CPU backend because " + e.what();
    }
  } else {
    backend_ = Backend::kCpu;
    selection_reason_ = std::string("cpu (") + origin + ")";
  }
  if (backend_ == Backend::kCpu) {
    device_name_ = "cpu (OpenMP, " + std::to_string(cpu_threads_) + " threads)";
  }
  if (!options.quiet) std::cerr << "vkslam: backend " << selection_reason_ << "\n";
}

Context::~Context() = default;
Context::Context(Context&&) noexcept = default;
Context& Context::operator=(Context&&) noexcept = default;

double Context::last_device_time_ms() const {
  return vulkan_ ? vulkan_->last_device_time_ms : -1.0;
}

Context::DeviceTally Context::device_tally() const {
  if (!vulkan_) return {};
  return {vulkan_->submit_count, vulkan_->device_time_total_ms};
}

std::vector<std::string> Context::validation_messages() const {
  return vulkan_ ? vulkan_->validation_messages() : std::vector<std::string>{};
}

}  // namespace vkslam
