// libFuzzer target: DecodeDepthPng and DecodeRgbPng on arbitrary bytes. Only vkslam::Error may
// escape; a returned image must hold width * height pixels, and no input may make the reader
// allocate more than the fuzzer's RSS limit (the header checks of PngReadOptions).
#include <cstddef>
#include <cstdint>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/image_io.h"

namespace {

template <typename Image>
void CheckImage(const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.data.size() != size_t(image.width) * size_t(image.height)) {
    __builtin_trap();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    CheckImage(vkslam::DecodeDepthPng(data, size, "fuzz.png"));
  } catch (const vkslam::Error&) {
  }
  try {
    CheckImage(vkslam::DecodeRgbPng(data, size, "fuzz.png"));
  } catch (const vkslam::Error&) {
  }
  return 0;
}
