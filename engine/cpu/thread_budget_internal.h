// Internal: how many OpenMP threads the CPU backend uses right now, when the caller left the
// number to vkslam (ContextOptions::cpu_threads = 0).
//
// Why: GCC's OpenMP spins a thread that waits at the end of a parallel region for milliseconds.
// Where another process keeps a core busy (a robot's other nodes), the thread that shares that
// core finishes its part late while its partner spins, and two threads ran 2-3x slower than one
// (bunny and TUM point-to-plane registration on 2 cores). The wait policy cannot be changed
// once libgomp is loaded, so the budget avoids the situation: it measures how many cores other
// processes keep busy and leaves those cores out.
//
// Every kernel gives the same bits for any thread count (its reductions are over fixed blocks),
// so the budget changes speed only, never results.
#pragma once

#include <cstdint>

namespace vkslam::engine {

// The threads to use on `cores` online cores when other processes keep `other_busy_cores`
// of them busy (in cores, from CPU time): every core busy at least half the time is left out;
// at least 1, at most `max_threads`.
int ThreadsBesideOtherLoad(int max_threads, int cores, double other_busy_cores);

class ThreadBudget {
 public:
  explicit ThreadBudget(int max_threads);

  // Re-measured at most every kSamplePeriodMs from /proc/stat (all processes' CPU time) and
  // /proc/self/stat (this process's): other processes' share is the difference. Until a first
  // interval has passed it is a guess from the tasks runnable at construction: /proc/loadavg's
  // running count less this process's own running threads (counting those as other load made
  // plane extraction 1.6x slower), so a short call under load starts with fewer threads.
  // Where /proc cannot be read it is max_threads.
  int Threads();

  static constexpr int64_t kSamplePeriodMs = 100;

 private:
  struct Sample {
    int64_t wall_ms = -1;
    uint64_t all_ticks = 0;   // every core, every state
    uint64_t busy_ticks = 0;  // every core, not idle or waiting for I/O
    uint64_t own_ticks = 0;   // this process, user + system
  };
  static bool Take(Sample* sample);

  int max_threads_;
  int cores_;
  int threads_;
  Sample last_;
};

}  // namespace vkslam::engine
