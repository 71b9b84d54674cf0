// --busy (busy.h).
#include "busy.h"

#include <ctime>

namespace vkslam {
namespace bench {
namespace {

double ThreadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

}  // namespace

BusyThread::BusyThread() : start_(std::chrono::steady_clock::now()) {
  thread_ = std::thread([this] {
    uint64_t x = 88172645463325252ull;
    while (!stop_.load(std::memory_order_relaxed)) {
      for (int i = 0; i < 4096; ++i) {  // xorshift: pure ALU work the compiler cannot drop
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
      }
      sink_.store(x, std::memory_order_relaxed);  // keeps the loop's result observable
      cpu_seconds_.store(ThreadCpuSeconds(), std::memory_order_relaxed);
    }
  });
}

BusyThread::~BusyThread() {
  stop_ = true;
  thread_.join();
}

nlohmann::json BusyThread::ToJson() const {
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  return {{"threads", 1},
          {"load", "one std::thread spinning on integer arithmetic (xorshift) for the whole run"},
          {"wall_s", wall},
          {"cpu_s", cpu_seconds_.load()},
          {"core_share", wall > 0 ? cpu_seconds_.load() / wall : 0.0}};
}

}  // namespace bench
}  // namespace vkslam
