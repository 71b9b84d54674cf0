#include "vkslam/engine/diagnostics.h"

#include <algorithm>
#include <chrono>
#include <vector>

#include "vkslam/engine/command_stream.h"
#include "vkslam/engine/error.h"

namespace vkslam {

RoundTripStats MeasureEmptyDispatchRoundTrip(Context& context, int runs) {
  engine::VulkanDevice* device = context.vulkan();
  if (device == nullptr) {
    throw Error(Error::Category::kUnsupported, "empty-dispatch round trip needs the Vulkan backend");
  }
  if (runs < 1) throw Error(Error::Category::kInvalidArgument, "runs must be >= 1");
  const engine::ComputeKernel& kernel = device->Kernel("empty", 1, 0, {1, 1, 1});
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

}  // namespace vkslam
