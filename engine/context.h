// vkslam::Context — owns the compute backend every kernel call runs on.
//
// Backend::kVulkan runs kernels as compute shaders on a Vulkan 1.1+ device (discrete GPU,
// integrated GPU, or a CPU implementation such as Mesa's lavapipe). Backend::kCpu runs the
// OpenMP twin of every shader; it gives the same answers within the tolerances each kernel
// header states.
//
// Backend::kAuto takes a real GPU (discrete > integrated > virtual), else the CPU backend. It never
// takes a CPU Vulkan device (lavapipe): that runs the same shaders several times slower than the
// CPU backend on the same cores, so it is used only when asked for (Backend::kVulkan,
// VKSLAM_BACKEND=vulkan, or a device index: ContextOptions::device_index / VKSLAM_DEVICE). The
// choice and its reason are logged once to stderr (unless ContextOptions::quiet) and kept in
// selection_reason(), e.g. "auto chose the CPU backend: the only Vulkan device, llvmpipe, is a
// CPU implementation (slower than the CPU backend on the same cores); VKSLAM_BACKEND=vulkan uses
// it".
//
// The environment variable VKSLAM_BACKEND=cpu|vulkan|auto overrides Backend::kAuto (the
// default), so users and CI can steer any program that leaves the choice to vkslam; an explicit
// kCpu or kVulkan request is honoured as asked. Asking for kVulkan when no device is usable
// throws Error (kDevice) whose message says why: no loader library, no ICD / physical device, no
// compute queue, too old. VKSLAM_DEVICE=<index> must be a whole non-negative decimal index of
// ListVulkanDevices(); anything else ("abc", "0x", "-1", out of range) throws Error
// (kInvalidArgument) naming the variable, its value and the valid indices.
//
// Device limits: a kernel whose buffers exceed the device's maxStorageBufferRange (128 MiB on
// lavapipe, at least 128 MiB and commonly 2-4 GiB on GPUs: e.g. a 4096x4096 depth image's
// vec4 maps are 256 MiB) throws Error (kUnsupported) naming the buffer, both sizes and the
// device, and the CPU backend (--backend cpu, Backend::kCpu, VKSLAM_BACKEND=cpu), which has no
// such limit; when kAuto picked the device the message says so. There is no silent per-call
// fallback: a call runs on the backend the context holds.
//
// CPU threads under contention: libgomp reads OMP_WAIT_POLICY once, when it is loaded, and by
// default spins a waiting thread for milliseconds; with another process busy on a core, two
// threads then ran 2-3x slower than one (bunny and TUM point-to-plane registration, 2 cores).
// With ContextOptions::cpu_threads = 0 (the default) the CPU backend therefore measures, at most
// every 100 ms, how many cores other processes keep busy and leaves them out (cpu_threads()
// may change between calls; results do not: every kernel gives the same bits for any thread
// count). A fixed cpu_threads is used as given; OMP_WAIT_POLICY=passive also avoids the spin.
//
// A Context is not thread-safe: use one per thread. It is movable, not copyable.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vkslam/engine/enum_names.h"

namespace vkslam {

enum class Backend { kCpu, kVulkan, kAuto };
template <>
struct EnumNames<Backend> {
  static constexpr const char* kWhat = "backend";
  static constexpr NamedValue<Backend> kTable[] = {
      {Backend::kCpu, "cpu"}, {Backend::kVulkan, "vulkan"}, {Backend::kAuto, "auto"}};
};

// The backend VKSLAM_BACKEND asks for, kAuto when unset; *origin (optional) is set to
// "VKSLAM_BACKEND" when it is set. Throws like ParseEnum on a bad value.
Backend BackendFromEnvironment(std::string* origin = nullptr);

struct ContextOptions {
  // Enable VK_LAYER_KHRONOS_validation and count every message it emits (see
  // Context::validation_messages()). Also switched on by VKSLAM_VALIDATION=1. Throws if the
  // layer is not installed (Debian: vulkan-validationlayers).
  bool enable_validation = false;
  // Index into ListVulkanDevices() to force a device (any type, also under kAuto); -1 picks by
  // type (discrete > integrated > virtual > CPU, CPU only for kVulkan); < -1 throws. Overridden
  // by VKSLAM_DEVICE=<index>.
  int device_index = -1;
  // Do not print the one-line backend choice to stderr.
  bool quiet = false;
  // OpenMP threads for the CPU backend; 0: up to the OpenMP default (omp_get_max_threads), fewer
  // while other processes keep cores busy (see "CPU threads under contention" above).
  int cpu_threads = 0;
  // Keep every storage buffer out of host-visible memory and move data through staging
  // buffers, as on a discrete GPU, even where memory is unified (tests use it to exercise
  // that path on lavapipe).
  bool force_staging_buffers = false;

  // Empty when every field is in range, else the first broken rule naming the field. That
  // device_index names an existing device is checked when the Vulkan device is opened.
  std::string Validate() const;
};

// One Vulkan physical device as seen by the loader.
struct DeviceInfo {
  int index = 0;
  std::string name;
  std::string type;  // "discrete", "integrated", "virtual", "cpu", "other"
  std::string api_version;
  std::string driver;
  bool has_compute_queue = false;
  bool usable = false;          // Vulkan >= 1.1 and a compute queue
  std::string unusable_reason;  // empty when usable
  uint32_t subgroup_size = 0;
  uint64_t max_storage_buffer_range = 0;
};

// Lists the Vulkan devices; empty (with *why set) when no loader or no device exists.
std::vector<DeviceInfo> ListVulkanDevices(std::string* why = nullptr);

namespace engine {
class VulkanDevice;  // internal: only engine/ and kernels/ see its definition
class ThreadBudget;  // internal: engine/cpu/thread_budget_internal.h
}

class Context {
 public:
  explicit Context(Backend requested = Backend::kAuto, const ContextOptions& options = {});
  ~Context();
  Context(Context&&) noexcept;
  Context& operator=(Context&&) noexcept;
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  // The backend actually in use: kCpu or kVulkan, never kAuto.
  Backend backend() const { return backend_; }
  // "cpu (OpenMP, N threads)" or the Vulkan device name.
  const std::string& device_name() const { return device_name_; }
  // Why this backend was chosen (the line the context logs, without "vkslam: ").
  const std::string& selection_reason() const { return selection_reason_; }
  // OpenMP threads the CPU backend's next call uses: ContextOptions::cpu_threads when set, else
  // the OpenMP default less the cores other processes keep busy.
  int cpu_threads() const;

  // Device time in milliseconds of the last submit, from Vulkan timestamp queries; negative on
  // the CPU backend or where the device has no timestamps.
  double last_device_time_ms() const;

  // Submits to the Vulkan device since the context was created, and their summed device time
  // (ms, from timestamps): with a wall clock around a call, how much of it the device worked
  // and how many host round trips it made. Zero on the CPU backend.
  struct DeviceTally {
    uint64_t submits = 0;
    double device_ms = 0.0;
  };
  DeviceTally device_tally() const;

  // Messages the validation layer emitted since the context was created (enable_validation).
  std::vector<std::string> validation_messages() const;

  // Internal: the Vulkan device, or nullptr on the CPU backend.
  engine::VulkanDevice* vulkan() const { return vulkan_.get(); }

 private:
  Backend backend_ = Backend::kCpu;
  std::string device_name_;
  std::string selection_reason_;
  int cpu_threads_ = 1;  // the most the CPU backend uses
  std::unique_ptr<engine::ThreadBudget> thread_budget_;  // null when cpu_threads was given
  std::unique_ptr<engine::VulkanDevice> vulkan_;
};

}  // namespace vkslam
