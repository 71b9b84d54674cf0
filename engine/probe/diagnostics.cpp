#include "vkslam/engine/probe/diagnostics.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "vkslam/engine/vulkan/command_stream.h"
#include "vkslam/engine/error.h"

namespace vkslam {
namespace {

// The Vulkan device of `context` for a measurement `what` timed by device timestamps.
engine::VulkanDevice* TimedDevice(Context& context, const char* what) {
  engine::VulkanDevice* device = context.vulkan();
  if (device == nullptr) {
    throw Error(Error::Category::kUnsupported, std::string(what) + " needs the Vulkan backend");
  }
  if (!device->has_timestamps()) {
    throw Error(Error::Category::kUnsupported,
                std::string(what) + " needs timestamp queries, which '" +
                    context.device_name() + "' does not support");
  }
  return device;
}

}  // namespace

RoundTripStats MeasureEmptyDispatchRoundTrip(Context& context, int runs) {
  engine::VulkanDevice* device = context.vulkan();
  if (device == nullptr) {
    throw Error(Error::Category::kUnsupported, "empty-dispatch round trip needs the Vulkan backend");
  }
  if (runs < 1) throw Error(Error::Category::kInvalidArgument, "runs must be >= 1");
  const engine::ComputeKernel& kernel = device->Kernel(engine::ShaderId::kEmpty, 1, 0, {1, 1, 1});
  engine::DeviceBuffer& scratch = device->Workspace("diagnostics.empty", 16);
  engine::CommandStream stream(*device);
  std::vector<double> us;
  for (int i = -3; i < runs; ++i) {  // three warm-up runs cover the shader JIT
    const auto t0 = std::chrono::steady_clock::now();
    stream.DispatchRaw(kernel, {{&scratch, engine::Access::kWrite}}, nullptr, 0, 1, 1, 1);
    stream.Submit();
    const auto t1 = std::chrono::steady_clock::now();
    if (i >= 0) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  std::sort(us.begin(), us.end());
  return {us[us.size() / 2], us.front(), us.back(), runs};
}

StreamWriteStats MeasureStreamWrite(Context& context, int width, int height, int runs, int warmup,
                                    int group_x, int group_y) {
  engine::VulkanDevice* device = TimedDevice(context, "stream-write floor");
  if (width < 1 || height < 1 || runs < 1 || warmup < 0) {
    throw Error(Error::Category::kInvalidArgument,
                "stream-write floor: size " + std::to_string(width) + "x" +
                    std::to_string(height) + ", runs " + std::to_string(runs) + ", warmup " +
                    std::to_string(warmup) + " (need a size >= 1x1, runs >= 1, warmup >= 0)");
  }
  engine::Workgroup wg = device->ImageWorkgroup();
  if (group_x > 0 && group_y > 0) wg = {uint32_t(group_x), uint32_t(group_y), 1};
  const size_t n = size_t(width) * size_t(height);
  const engine::ComputeKernel& kernel = device->Kernel(engine::ShaderId::kStreamWrite, 3, 16, wg);
  engine::DeviceBuffer& depth = device->Workspace("diagnostics.stream_depth", (n + 1) / 2 * 4);
  engine::DeviceBuffer& first = device->Workspace("diagnostics.stream_first", n * 16);
  engine::DeviceBuffer& second = device->Workspace("diagnostics.stream_second", n * 16);
  const std::vector<uint32_t> words((n + 1) / 2, 0x3f803f80u);
  const int32_t push[4] = {width, height, 0, 0};
  engine::CommandStream stream(*device);
  stream.Upload(depth, words.data(), words.size() * 4);
  StreamWriteStats stats;
  stats.width = width;
  stats.height = height;
  stats.group_x = int(wg.x);
  stats.group_y = int(wg.y);
  stats.warmup = warmup;
  stats.bytes_moved = 34.0 * double(n);
  for (int i = -warmup; i < runs; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    stream.Dispatch(kernel,
                    {{&depth, engine::Access::kRead},
                     {&first, engine::Access::kWrite},
                     {&second, engine::Access::kWrite}},
                    push, engine::GroupsFor(uint32_t(width), wg.x),
                    engine::GroupsFor(uint32_t(height), wg.y));
    const double device_ms = stream.Submit();
    const auto t1 = std::chrono::steady_clock::now();
    if (i < 0) continue;
    stats.wall_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    stats.device_ms.push_back(device_ms);
  }
  return stats;
}

double LoadFloorStats::NsPerLoad() const {
  if (device_ms.empty() || invocations < 1 || loads < 1) return 0.0;
  std::vector<double> sorted = device_ms;
  std::sort(sorted.begin(), sorted.end());
  return sorted[sorted.size() / 2] * 1e6 / (double(invocations) * double(loads));
}

LoadFloorStats MeasureLoadFloor(Context& context, LoadPattern pattern, int runs, int invocations,
                                int loads, int warmup) {
  engine::VulkanDevice* device = TimedDevice(context, "load floor");
  if (invocations < 1 || loads < 1 || runs < 1 || warmup < 0) {
    throw Error(Error::Category::kInvalidArgument,
                "load floor: " + std::to_string(invocations) + " invocations, " +
                    std::to_string(loads) + " loads, runs " + std::to_string(runs) +
                    ", warmup " + std::to_string(warmup) +
                    " (need invocations, loads and runs >= 1, warmup >= 0)");
  }
  constexpr uint32_t kDataCount = 1u << 16;  // 1 MiB of vec4: cache-resident
  const engine::Workgroup wg{64, 1, 1};
  const engine::ComputeKernel& kernel = device->Kernel(engine::ShaderId::kLoadFloor, 2, 16, wg);
  engine::DeviceBuffer& data = device->Workspace("diagnostics.load_data", size_t(kDataCount) * 16);
  std::vector<float> values(size_t(kDataCount) * 4);
  for (size_t k = 0; k < kDataCount; ++k) {  // x * y + z = 5 at every element
    values[4 * k] = 1.0f;
    values[4 * k + 1] = 2.0f;
    values[4 * k + 2] = 3.0f;
    values[4 * k + 3] = 0.0f;
  }
  const int32_t push[4] = {int32_t(kDataCount), int32_t(pattern), loads, 0};
  // Whole groups: the shader has no bound, so the buffer holds every invocation of the last.
  const uint32_t groups = engine::GroupsFor(uint32_t(invocations), wg.x);
  const size_t total = size_t(groups) * wg.x;
  std::vector<float> sums(total);
  engine::DeviceBuffer out(*device, total * 4, "diagnostics.load_out");
  engine::CommandStream stream(*device);
  stream.Upload(data, values.data(), values.size() * 4);
  LoadFloorStats stats;
  stats.pattern = pattern;
  stats.invocations = int(total);
  stats.loads = loads;
  for (int i = -warmup; i < runs; ++i) {
    stream.Dispatch(kernel, {{&data, engine::Access::kRead}, {&out, engine::Access::kWrite}},
                    push, groups);
    if (i == runs - 1) stream.Download(out, sums.data(), sums.size() * 4);
    const double device_ms = stream.Submit();
    if (i >= 0) stats.device_ms.push_back(device_ms);
  }
  for (float v : sums) stats.checksum += v;
  return stats;
}

}  // namespace vkslam
