// libFuzzer target: ParseMatrix4 (host/io/matrix_io.h) on arbitrary bytes. Only vkslam::Error
// may escape; a returned matrix is finite.
#include <cstddef>
#include <cstdint>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/matrix_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    if (!vkslam::ParseMatrix4(data, size, "fuzz.txt").allFinite()) __builtin_trap();
  } catch (const vkslam::Error&) {
  }
  return 0;
}
