#include "machine_limits.h"

#include <omp.h>
#include <sys/mman.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>
#include <stdexcept>

#include "vkslam/engine/probe/diagnostics.h"

namespace vkslam {
namespace bench {
namespace {

struct FreeDeleter {
  void operator()(double* p) const { std::free(p); }
};
using Buffer = std::unique_ptr<double[], FreeDeleter>;

Buffer Allocate(size_t count) {
  const size_t bytes = (count * sizeof(double) + 63) / 64 * 64;
  auto* p = static_cast<double*>(std::aligned_alloc(64, bytes));
  if (p == nullptr) throw std::bad_alloc();
  return Buffer(p);
}

// Writes every element from the thread that will later stream it (static schedule).
void FirstTouch(double* p, long count, double value, int threads) {
#pragma omp parallel for schedule(static) num_threads(threads)
  for (long i = 0; i < count; ++i) p[i] = value;
}

double NowMs() {
  using Clock = std::chrono::steady_clock;
  return std::chrono::duration<double, std::milli>(Clock::now().time_since_epoch()).count();
}

Record MakeRecord(const char* kernel, int threads, size_t array_bytes) {
  Record record;
  record.kernel = kernel;
  record.impl = "machine";
  record.device = "host memory";
  record.threads = threads;
  record.warmup = 1;
  record.settings["array_bytes"] = array_bytes;
  return record;
}

// One untimed pass (page placement, caches), then `runs` timed ones.
template <typename Pass>
void TimePasses(Record* record, int runs, const Pass& pass) {
  pass();
  for (int run = 0; run < runs; ++run) {
    const double start = NowMs();
    pass();
    record->wall_ms.push_back(NowMs() - start);
  }
}

}  // namespace

Record MeasureMemcpyBandwidth(int threads, int runs, size_t array_bytes) {
  const long count = static_cast<long>(array_bytes / sizeof(double));
  Buffer a = Allocate(count);
  Buffer b = Allocate(count);
  FirstTouch(a.get(), count, 0.0, threads);
  FirstTouch(b.get(), count, 1.0, threads);

  auto pass = [&]() {
#pragma omp parallel num_threads(threads)
    {
      const long n = omp_get_num_threads();
      const long t = omp_get_thread_num();
      const long begin = count * t / n;
      const long end = count * (t + 1) / n;
      std::memcpy(a.get() + begin, b.get() + begin, size_t(end - begin) * sizeof(double));
    }
  };

  Record record = MakeRecord("memcpy", threads, array_bytes);
  TimePasses(&record, runs, pass);
  if (a[count / 2] != 1.0) record.note = "memcpy check failed";
  record.bytes_moved = 2.0 * double(count * sizeof(double));
  record.bytes_formula = "2 * array_bytes (read src + write dst)";
  return record;
}

Record MeasureTriadBandwidth(int threads, int runs, size_t array_bytes) {
  const long count = static_cast<long>(array_bytes / sizeof(double));
  Buffer a = Allocate(count);
  Buffer b = Allocate(count);
  Buffer c = Allocate(count);
  FirstTouch(a.get(), count, 0.0, threads);
  FirstTouch(b.get(), count, 1.0, threads);
  FirstTouch(c.get(), count, 2.0, threads);
  const double s = 3.0;
  double* const pa = a.get();
  const double* const pb = b.get();
  const double* const pc = c.get();

  auto pass = [&]() {
#pragma omp parallel for schedule(static) num_threads(threads)
    for (long i = 0; i < count; ++i) pa[i] = pb[i] + s * pc[i];
  };

  Record record = MakeRecord("triad", threads, array_bytes);
  TimePasses(&record, runs, pass);
  if (pa[count / 2] != 7.0) record.note = "triad check failed";
  record.bytes_moved = 3.0 * double(count * sizeof(double));
  record.bytes_formula = "3 * array_bytes (read b, c + write a; no write-allocate)";
  return record;
}

Record MeasureFirstTouchBandwidth(int threads, int runs, size_t array_bytes) {
  auto pass = [&]() {
    void* region = mmap(nullptr, array_bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS,
                        -1, 0);
    if (region == MAP_FAILED) throw std::runtime_error("first-touch: mmap failed");
    char* bytes = static_cast<char*>(region);
#pragma omp parallel num_threads(threads)
    {
      const size_t n = size_t(omp_get_num_threads());
      const size_t t = size_t(omp_get_thread_num());
      const size_t begin = array_bytes * t / n;
      const size_t end = array_bytes * (t + 1) / n;
      std::memset(bytes + begin, 1, end - begin);
    }
    return bytes;
  };

  Record record = MakeRecord("first-touch", threads, array_bytes);
  munmap(pass(), array_bytes);
  for (int run = 0; run < runs; ++run) {
    const double start = NowMs();
    char* region = pass();
    record.wall_ms.push_back(NowMs() - start);
    munmap(region, array_bytes);
  }
  record.bytes_moved = double(array_bytes);
  record.bytes_formula = "array_bytes written into freshly mmap()ed pages (mmap + faults + "
                         "zeroing + memset; munmap untimed)";
  return record;
}

Record MeasureVulkanStreamBandwidth(Context& context, int threads, int width, int height,
                                    int runs) {
  const StreamWriteStats stats = MeasureStreamWrite(context, width, height, runs);
  Record record;
  record.kernel = "vulkan-stream";
  record.impl = "machine";
  record.device = context.device_name();
  record.threads = threads;
  record.width = width;
  record.height = height;
  record.warmup = stats.warmup;
  record.wall_ms = stats.wall_ms;
  record.device_ms = stats.device_ms;
  record.bytes_moved = stats.bytes_moved;
  record.bytes_formula = "34 B/px = 2 B depth read + 2 x vec4 written (normals output layout)";
  record.settings["workgroup"] = {stats.group_x, stats.group_y};
  record.settings["shader"] = "stream_write.comp";
  return record;
}

}  // namespace bench
}  // namespace vkslam
