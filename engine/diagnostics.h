// Engine self-measurements used by the benchmark and `vkslam devices`.
#pragma once

#include "vkslam/engine/context.h"

namespace vkslam {

struct RoundTripStats {
  double median_us = 0;
  double min_us = 0;
  double max_us = 0;
  int runs = 0;
};

// Records one dispatch of an empty compute shader (one workgroup), submits, waits on the fence;
// repeated `runs` times after a warm-up. Throws Error (kUnsupported) on the CPU backend.
RoundTripStats MeasureEmptyDispatchRoundTrip(Context& context, int runs = 100);

}  // namespace vkslam
