// libFuzzer target: the TUM RGB-D list parsers (ParseTumList for rgb.txt / depth.txt,
// ParseTumAssociations) on arbitrary bytes. Only vkslam::Error may escape; every entry returned
// has a finite timestamp and a non-empty path.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/tum_dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    for (const vkslam::TumFileEntry& e : vkslam::ParseTumList(data, size, "fuzz.txt")) {
      if (!std::isfinite(e.timestamp_s) || e.path.empty()) __builtin_trap();
    }
  } catch (const vkslam::Error&) {
  }
  try {
    for (const vkslam::TumFrame& f : vkslam::ParseTumAssociations(data, size, "fuzz.txt", "d")) {
      if (!std::isfinite(f.rgb_timestamp_s) || !std::isfinite(f.depth_timestamp_s) ||
          f.rgb_path.empty() || f.depth_path.empty()) {
        __builtin_trap();
      }
    }
  } catch (const vkslam::Error&) {
  }
  return 0;
}
