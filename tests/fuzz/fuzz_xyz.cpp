// libFuzzer target: ParseXyz on arbitrary bytes. Only vkslam::Error may escape the parser
// (anything else, a sanitizer report, a hang or an out-of-memory fails the run); a returned
// cloud must satisfy the PointCloud layout rules.
#include <cstddef>
#include <cstdint>

#include "fuzz_check.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/io/point_cloud_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    vkslam::fuzz::CheckLayout(vkslam::ParseXyz(data, size, "fuzz.xyz"));
  } catch (const vkslam::Error&) {
  }
  return 0;
}
