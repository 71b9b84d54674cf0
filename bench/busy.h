// --busy: CPU contention while the bench measures, as on a robot whose other nodes keep cores
// busy. One std::thread spins on integer arithmetic (no memory traffic beyond its own cache
// line, no sleeps, no system calls) from construction to destruction; the OS schedules it
// against the bench's threads like any other runnable thread.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <thread>

namespace vkslam {
namespace bench {

class BusyThread {
 public:
  BusyThread();
  ~BusyThread();  // stops and joins the thread
  BusyThread(const BusyThread&) = delete;
  BusyThread& operator=(const BusyThread&) = delete;

  // What the JSON meta records under "busy": threads, how it loads, seconds it ran so far, and
  // its CPU seconds (what it actually got of a core).
  nlohmann::json ToJson() const;

 private:
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> sink_{0};
  std::atomic<double> cpu_seconds_{0.0};
  std::chrono::steady_clock::time_point start_;
  std::thread thread_;
};

}  // namespace bench
}  // namespace vkslam
