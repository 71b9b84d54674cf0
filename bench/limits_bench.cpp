// vkslam-bench section: machine limits (bench.h, machine_limits.h).
#include <cstdio>
#include <set>
#include <string>

#include "bench.h"
#include "machine_limits.h"
#include "vkslam/engine/probe/diagnostics.h"

namespace vkslam {
namespace bench {

void Bench::MeasureMachineLimits() {
  std::set<int> thread_counts = {default_threads_, 1};
  std::printf("\n== Machine limits (arrays of %zu MiB, median of %d, GB = 1e9 B)\n",
              kBandwidthArrayBytes >> 20, kBandwidthRuns);
  json limits = json::array();
  for (auto it = thread_counts.rbegin(); it != thread_counts.rend(); ++it) {
    const int threads = *it;
    Record copy = MeasureMemcpyBandwidth(threads, kBandwidthRuns);
    Record triad = MeasureTriadBandwidth(threads, kBandwidthRuns);
    copy.device = triad.device = "host memory (" + cpu_model_ + ")";
    limits_.memcpy_gb_per_s[threads] = copy.GbPerS();
    limits_.triad_gb_per_s[threads] = triad.GbPerS();
    const double limit = limits_.Limit(threads);
    copy.bandwidth_limit_gb_per_s = triad.bandwidth_limit_gb_per_s = limit;
    std::printf("threads %d: memcpy %.2f GB/s (min %.3f ms), triad %.2f GB/s (min %.3f ms) -> "
                "bandwidth limit %.2f GB/s\n",
                threads, copy.GbPerS(), Summarize(copy.wall_ms).min, triad.GbPerS(),
                Summarize(triad.wall_ms).min, limit);
    limits.push_back({{"threads", threads},
                      {"memcpy_gb_per_s", copy.GbPerS()},
                      {"triad_gb_per_s", triad.GbPerS()},
                      {"limit_gb_per_s", limit}});
    records_.push_back(copy);
    records_.push_back(triad);
    Record touch = MeasureFirstTouchBandwidth(threads, kFirstTouchRuns);
    touch.device = copy.device;
    touch.bandwidth_limit_gb_per_s = limit;
    std::printf("threads %d: first touch of fresh pages %.2f GB/s (not part of the limit; what "
                "writing newly allocated output costs)\n",
                threads, touch.GbPerS());
    limits.back()["first_touch_gb_per_s"] = touch.GbPerS();
    records_.push_back(touch);
  }
  meta_["bandwidth_limits"] = limits;
  MeasureVulkanStream();
  MeasureVulkanLoadFloor();
}

void Bench::MeasureVulkanStream() {
  if (!options_.run_vulkan) {
    Skip("vulkan-stream", "--backends excludes vulkan");
    return;
  }
  try {
    ContextOptions context_options;
    context_options.quiet = true;
    Context context(Backend::kVulkan, context_options);
    const int threads = LavapipeThreads(context.device_name());
    for (const DepthFrame& frame : frames_) {
      Record record = MeasureVulkanStreamBandwidth(context, threads, frame.depth.width,
                                                   frame.depth.height, kBandwidthRuns);
      if (threads > 0) record.bandwidth_limit_gb_per_s = limits_.Limit(threads);
      const Summary device = Summarize(record.device_ms);
      std::printf("vulkan-stream %dx%d on %s (workgroup %dx%d): device median %.3f ms = %.2f "
                  "GB/s (min %.3f ms), wall %.3f ms; the floor of any kernel writing two vec4 "
                  "per pixel there\n",
                  record.width, record.height, record.device.c_str(),
                  record.settings["workgroup"][0].get<int>(),
                  record.settings["workgroup"][1].get<int>(), device.median,
                  record.bytes_moved / (device.median * 1e-3) / 1e9, device.min,
                  Summarize(record.wall_ms).median);
      records_.push_back(std::move(record));
    }
  } catch (const std::exception& e) {
    Skip("vulkan-stream", e.what());
  }
}

// What one buffer read costs the device, by address pattern (engine/probe/diagnostics.h): a search
// reads one vec4 per point it tests, so this bounds its queries from below per point.
void Bench::MeasureVulkanLoadFloor() {
  if (!options_.run_vulkan) {
    Skip("vulkan-load", "--backends excludes vulkan");
    return;
  }
  try {
    ContextOptions context_options;
    context_options.quiet = true;
    Context context(Backend::kVulkan, context_options);
    nlohmann::json floor = nlohmann::json::object();
    std::string line;
    int invocations = 0, loads = 0;
    for (LoadPattern pattern :
         {LoadPattern::kUniform, LoadPattern::kContiguous, LoadPattern::kScattered}) {
      const LoadFloorStats stats = MeasureLoadFloor(context, pattern, kBandwidthRuns);
      invocations = stats.invocations;
      loads = stats.loads;
      floor[EnumName(pattern)] = {{"ns_per_load", stats.NsPerLoad()},
                                  {"device_ms", stats.device_ms}};
      char part[64];
      std::snprintf(part, sizeof(part), "%s%s %.3f", line.empty() ? "" : " / ", EnumName(pattern),
                    stats.NsPerLoad());
      line += part;
    }
    floor["invocations"] = invocations;
    floor["loads_per_invocation"] = loads;
    meta_["vulkan_load_floor"] = floor;
    std::printf("vulkan-load on %s: one vec4 read per invocation costs %s ns (device medians, "
                "%d invocations x %d reads of a 1 MiB buffer); the least a search can spend per "
                "point it tests there\n",
                context.device_name().c_str(), line.c_str(), invocations, loads);
  } catch (const std::exception& e) {
    Skip("vulkan-load", e.what());
  }
}

// The target "Vulkan within 2x of the CPU backend" against the device's own write
// floor: where even vulkan-stream's device time exceeds 2x the CPU kernel (reused output), no
// shader change can meet it on that device.
void Bench::ReportVulkanFloor() {
  bool header = false;
  for (const DepthFrame& frame : frames_) {
    const int width = frame.depth.width;
    const Record* floor = Find("vulkan-stream", "machine", width);
    if (floor == nullptr || floor->device_ms.empty()) continue;
    const double floor_ms = Summarize(floor->device_ms).median;
    for (const std::string kernel : {"normals-cross", "normals-pca5"}) {
      const Record* cpu = Find(kernel, "vkslam-cpu", width);
      const Record* vk = Find(kernel, "vkslam-vulkan", width);
      if (cpu == nullptr || cpu->reuse_wall_ms.empty()) continue;
      if (!header) {
        std::printf("\n== Vulkan floor vs target (Vulkan within 2x of vkslam-cpu, reused "
                    "output; floor = vulkan-stream device median)\n");
        std::printf("%-9s %-14s %10s %10s %10s %12s %10s  %s\n", "size", "kernel", "cpu_ms",
                    "target_ms", "floor_ms", "floor/cpu", "vk_dev_ms", "verdict");
        header = true;
      }
      const double cpu_ms = Summarize(cpu->reuse_wall_ms).median;
      const double vk_ms = vk != nullptr && !vk->reuse_device_ms.empty()
                               ? Summarize(vk->reuse_device_ms).median
                               : NAN;
      const bool feasible = floor_ms <= 2.0 * cpu_ms;
      const std::string verdict =
          feasible ? "floor within target" : "infeasible on this device (floor > 2x cpu)";
      std::printf("%-9s %-14s %10.3f %10.3f %10.3f %12.2f %10.3f  %s\n",
                  Format("%dx%d", width, frame.depth.height).c_str(), kernel.c_str(), cpu_ms,
                  2.0 * cpu_ms, floor_ms, floor_ms / cpu_ms, vk_ms, verdict.c_str());
      ratios_.push_back({{"width", width},
                         {"height", frame.depth.height},
                         {"ours_impl", "vkslam-vulkan"},
                         {"ours_kernel", kernel},
                         {"peer_impl", "vkslam-cpu"},
                         {"peer_threads", cpu->threads},
                         {"peer_reused_output_median_ms", cpu_ms},
                         {"vulkan_stream_floor_device_ms", floor_ms},
                         {"vulkan_reused_output_device_median_ms", vk_ms},
                         {"floor_over_cpu", floor_ms / cpu_ms},
                         {"target_2x_feasible", feasible}});
    }
  }
}
}  // namespace bench
}  // namespace vkslam
