// Engine self-measurements used by the benchmark and `vkslam devices`.
#pragma once

#include <vector>

#include "vkslam/engine/context.h"
#include "vkslam/engine/enum_names.h"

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

// Device write floor of a kernel with the normals output layout (shaders/probe/stream_write.comp):
// a width x height dispatch in which every invocation reads its pixel's 32-bit depth word and
// writes two vec4, with no math, so no kernel producing that output can be faster on this
// device. One dispatch per submit, buffers reused; `warmup` untimed submits (shader JIT) come
// first. The workgroup is the device's image workgroup unless group_x and group_y are > 0.
struct StreamWriteStats {
  int width = 0;
  int height = 0;
  int group_x = 0;  // workgroup shape that ran
  int group_y = 0;
  int warmup = 0;
  std::vector<double> device_ms;  // Vulkan timestamps around the dispatch, one per submit
  std::vector<double> wall_ms;    // record + submit + fence wait, one per submit
  // Per call: 2 B depth read + 32 B written per pixel (each depth word serves two pixels).
  double bytes_moved = 0;
};

// Throws Error (kUnsupported) on the CPU backend or where the device has no timestamps, and
// Error (kInvalidArgument) for a non-positive size or runs < 1.
StreamWriteStats MeasureStreamWrite(Context& context, int width, int height, int runs,
                                    int warmup = 3, int group_x = 0, int group_y = 0);

// Device cost of one buffer read (shaders/probe/load_floor.comp): `invocations` invocations each read
// `loads` vec4 from a 1 MiB buffer, all at the same address, at contiguous ones across a
// subgroup, or at scattered ones. No search can read its data for less than this per read on
// this device. One dispatch per submit after `warmup` untimed ones.
enum class LoadPattern { kUniform = 0, kContiguous = 1, kScattered = 2 };
template <>
struct EnumNames<LoadPattern> {
  static constexpr const char* kWhat = "load pattern";
  static constexpr NamedValue<LoadPattern> kTable[] = {{LoadPattern::kUniform, "uniform"},
                                                       {LoadPattern::kContiguous, "contiguous"},
                                                       {LoadPattern::kScattered, "scattered"}};
};

struct LoadFloorStats {
  LoadPattern pattern = LoadPattern::kUniform;
  int invocations = 0;
  int loads = 0;                  // per invocation
  std::vector<double> device_ms;  // Vulkan timestamps around the dispatch, one per submit
  double checksum = 0;            // sum of every invocation's output (each read adds 5)
  // The median device time per read and invocation, in ns.
  double NsPerLoad() const;
};

// Throws as MeasureStreamWrite does (no Vulkan, no timestamps, a count or runs < 1).
LoadFloorStats MeasureLoadFloor(Context& context, LoadPattern pattern, int runs,
                                int invocations = 32768, int loads = 256, int warmup = 3);

}  // namespace vkslam
