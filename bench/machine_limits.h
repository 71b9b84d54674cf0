// Memory-bandwidth ceilings of the machine, measured in the same process as the kernels.
//
// Both use three (memcpy: two) arrays of `array_bytes` each, first touched by the same OpenMP
// threads (static schedule) that later stream them, so pages sit where the threads run.
// Bytes are counted the STREAM way: what the loop reads plus what it writes, with no extra
// charge for the write-allocate read of the destination.
//   memcpy: each of `threads` threads memcpy()s its contiguous 1/threads share of b into a;
//           bytes = 2 * array_bytes.
//   triad:  a[i] = b[i] + s * c[i] over doubles, `#pragma omp parallel for`;
//           bytes = 3 * array_bytes.
//   first-touch: mmap() a fresh anonymous region of array_bytes and memset() it (each thread
//           its share), munmap() untimed; bytes = array_bytes. This is what a call pays the
//           first time it writes freshly allocated output (page faults + kernel zeroing); it is
//           reported beside the limits, not counted in them.
// One untimed pass precedes the `runs` timed passes.
//
// The Vulkan device has its own ceiling (vulkan-stream): the engine's stream-write floor
// (MeasureStreamWrite, shaders/probe/stream_write.comp), a dispatch shaped like the normals kernels
// that reads each pixel's depth word and writes two vec4 with no math; bytes = 34 per pixel
// (2 B depth read + 32 B written). No normals kernel on that device can beat its device time.
#pragma once

#include <cstddef>

#include "bench_common.h"
#include "vkslam/engine/context.h"
#include "vkslam/engine/probe/diagnostics.h"

namespace vkslam {
namespace bench {

constexpr size_t kBandwidthArrayBytes = size_t(64) << 20;  // 64 MiB per array

Record MeasureMemcpyBandwidth(int threads, int runs, size_t array_bytes = kBandwidthArrayBytes);
Record MeasureTriadBandwidth(int threads, int runs, size_t array_bytes = kBandwidthArrayBytes);
Record MeasureFirstTouchBandwidth(int threads, int runs,
                                  size_t array_bytes = kBandwidthArrayBytes);
// Record "vulkan-stream": wall_ms = record + submit + fence wait of each timed dispatch,
// device_ms = its timestamps; 3 untimed warm-up submits (JIT) first. `threads` is stored as
// given (lavapipe's worker threads). Throws like MeasureStreamWrite.
Record MeasureVulkanStreamBandwidth(Context& context, int threads, int width, int height,
                                    int runs);

}  // namespace bench
}  // namespace vkslam
