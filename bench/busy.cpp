// --busy (busy.h).
#include "busy.h"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <ctime>
#include <stdexcept>

namespace vkslam {
namespace bench {

BusyProcess::BusyProcess() : start_(std::chrono::steady_clock::now()) {
  child_ = fork();
  if (child_ < 0) throw std::runtime_error("--busy: fork failed");
  if (child_ == 0) {
    // The child only computes: no allocation, no locks (the parent may hold any).
    prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlive the bench
    volatile uint64_t sink = 0;
    uint64_t x = 88172645463325252ull;
    for (;;) {
      for (int i = 0; i < 4096; ++i) {  // xorshift: pure ALU work the compiler cannot drop
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
      }
      sink = x;
    }
  }
}

BusyProcess::~BusyProcess() {
  if (child_ <= 0) return;
  kill(child_, SIGKILL);
  waitpid(child_, nullptr, 0);
}

nlohmann::json BusyProcess::ToJson() const {
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  double cpu = -1.0;
  clockid_t clock;
  timespec t{};
  if (clock_getcpuclockid(child_, &clock) == 0 && clock_gettime(clock, &t) == 0) {
    cpu = double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
  }
  return {{"processes", 1},
          {"load", "one child process spinning on integer arithmetic (xorshift) for the whole run"},
          {"wall_s", wall},
          {"cpu_s", cpu},
          {"core_share", wall > 0 && cpu >= 0 ? cpu / wall : 0.0}};
}

}  // namespace bench
}  // namespace vkslam
