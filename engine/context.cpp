#include "vkslam/engine/context.h"

#include <omp.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <iostream>

#include "vkslam/engine/cpu/thread_budget_internal.h"
#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/engine/vulkan/vulkan_device.h"

namespace vkslam {

Backend BackendFromEnvironment(std::string* origin) {
  const char* env = std::getenv("VKSLAM_BACKEND");
  if (env == nullptr || env[0] == '\0') return Backend::kAuto;
  if (origin != nullptr) *origin = "VKSLAM_BACKEND";
  return ParseEnum<Backend>(env);
}

std::string ContextOptions::Validate() const {
  return FieldCheck("ContextOptions")
      .Rule(cpu_threads >= 0, "cpu_threads", std::to_string(cpu_threads), "must be >= 0")
      .Rule(device_index >= -1, "device_index", std::to_string(device_index),
            "must be -1 (choose by type) or a device index")
      .problem();
}

std::vector<DeviceInfo> ListVulkanDevices(std::string* why) {
  std::string local;
  return engine::VulkanDevice::Enumerate(why != nullptr ? why : &local);
}

Context::Context(Backend requested, const ContextOptions& options) {
  std::string origin = "requested";
  if (requested == Backend::kAuto) requested = BackendFromEnvironment(&origin);
  ThrowIfInvalid(options.Validate());
  cpu_threads_ = options.cpu_threads > 0 ? options.cpu_threads : omp_get_max_threads();
  if (options.cpu_threads == 0 && cpu_threads_ > 1) {
    thread_budget_ = std::make_unique<engine::ThreadBudget>(cpu_threads_);
  }

  if (requested != Backend::kCpu) {
    // Left to auto, a CPU Vulkan device (lavapipe) is passed over: it runs the same shaders
    // several times slower than the CPU backend on the same cores.
    const bool automatic = requested == Backend::kAuto;
    try {
      vulkan_ = std::make_unique<engine::VulkanDevice>(options, !automatic);
      vulkan_->chosen_automatically = automatic;
      backend_ = Backend::kVulkan;
      device_name_ = vulkan_->info().name;
      const std::string device = vulkan_->info().type + " device '" + device_name_ + "'";
      selection_reason_ = automatic ? "auto chose the Vulkan backend: " + device
                                    : "backend vulkan (" + origin + "): " + device;
    } catch (const Error& e) {
      if (!automatic || e.category() != Error::Category::kDevice) throw;
      backend_ = Backend::kCpu;
      // The reason without Error's "vkslam (device): " prefix: it reads as one sentence.
      std::string why = e.what();
      const std::string prefix = std::string("vkslam (") + CategoryName(e.category()) + "): ";
      if (why.compare(0, prefix.size(), prefix) == 0) why.erase(0, prefix.size());
      selection_reason_ = "auto chose the CPU backend: " + why;
    }
  } else {
    backend_ = Backend::kCpu;
    selection_reason_ = "backend cpu (" + origin + ")";
  }
  if (backend_ == Backend::kCpu) {
    device_name_ = "cpu (OpenMP, " + std::to_string(cpu_threads_) + " threads)";
  }
  if (!options.quiet) std::cerr << "vkslam: " << selection_reason_ << "\n";
}

int Context::cpu_threads() const {
  return thread_budget_ != nullptr ? thread_budget_->Threads() : cpu_threads_;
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
