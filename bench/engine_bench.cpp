// vkslam-bench section: engine overhead (bench.h).
#include <cstdio>

#include "bench.h"
#include "vkslam/engine/probe/diagnostics.h"

namespace vkslam {
namespace bench {

void Bench::MeasureEngine() {
  std::printf("\n== Engine\n");
  if (!options_.run_vulkan) {
    Skip("empty-dispatch round trip", "--backends excludes vulkan");
    return;
  }
  try {
    ContextOptions context_options;
    context_options.quiet = true;
    Context context(Backend::kVulkan, context_options);
    const RoundTripStats stats = MeasureEmptyDispatchRoundTrip(context, kRoundTripRuns);
    std::printf("empty dispatch + submit + fence wait on %s: median %.1f us, min %.1f us, max "
                "%.1f us (%d runs)\n",
                context.device_name().c_str(), stats.median_us, stats.min_us, stats.max_us,
                stats.runs);
    engine_ = {{"kernel", "empty-dispatch"},
               {"impl", "vkslam-vulkan"},
               {"device", context.device_name()},
               {"threads", LavapipeThreads(context.device_name())},
               {"width", 0},
               {"height", 0},
               {"runs", stats.runs},
               {"median_ms", stats.median_us * 1e-3},
               {"min_ms", stats.min_us * 1e-3},
               {"max_ms", stats.max_us * 1e-3},
               {"median_us", stats.median_us},
               {"min_us", stats.min_us},
               {"max_us", stats.max_us}};
  } catch (const std::exception& e) {
    Skip("empty-dispatch round trip", e.what());
  }
}
}  // namespace bench
}  // namespace vkslam
