// --busy: CPU contention while the bench measures, as on a robot whose other nodes keep cores
// busy. A child process (fork) spins on integer arithmetic (no memory traffic beyond its own
// cache line, no sleeps, no system calls) from construction to destruction; the OS schedules
// it against the bench's threads like any other runnable process. A process, not a thread of
// the bench: the CPU backend's thread budget (engine/cpu/) tells other processes' load from
// its own, and a robot's other nodes are other processes.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <nlohmann/json.hpp>

namespace vkslam {
namespace bench {

class BusyProcess {
 public:
  BusyProcess();   // throws std::runtime_error when fork fails
  ~BusyProcess();  // kills and reaps the child
  BusyProcess(const BusyProcess&) = delete;
  BusyProcess& operator=(const BusyProcess&) = delete;

  // What the JSON meta records under "busy": how it loads, seconds it ran so far, its CPU
  // seconds and their share of the wall time (what it actually got of a core).
  nlohmann::json ToJson() const;

 private:
  std::chrono::steady_clock::time_point start_;
  pid_t child_ = -1;
};

}  // namespace bench
}  // namespace vkslam
