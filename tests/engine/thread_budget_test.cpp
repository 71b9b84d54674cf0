// The CPU backend's thread budget (engine/cpu/thread_budget_internal.h): cores that other
// processes keep busy are left out, so two threads never wait on a core another process holds.
#include "vkslam/engine/cpu/thread_budget_internal.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "vkslam/engine/context.h"

namespace vkslam {
namespace {

TEST(ThreadBudget, LeavesOutTheCoresOtherProcessesKeepBusy) {
  EXPECT_EQ(engine::ThreadsBesideOtherLoad(2, 2, 0.0), 2);
  EXPECT_EQ(engine::ThreadsBesideOtherLoad(2, 2, 0.3), 2);
  EXPECT_EQ(engine::ThreadsBesideOtherLoad(2, 2, 0.6), 1);  // busy more than half the time
  EXPECT_EQ(engine::ThreadsBesideOtherLoad(2, 2, 1.0), 1);
  EXPECT_EQ(engine::ThreadsBesideOtherLoad(2, 2, 5.0), 1);  // never fewer than one
  EXPECT_EQ(engine::ThreadsBesideOtherLoad(4, 8, 3.0), 4);  // never more than asked
  EXPECT_EQ(engine::ThreadsBesideOtherLoad(8, 8, 3.0), 5);
  EXPECT_EQ(engine::ThreadsBesideOtherLoad(2, 2, -1.0), 2);  // clock noise
  EXPECT_EQ(engine::ThreadsBesideOtherLoad(2, 2, NAN), 2);
}

// A child process that spins on one core for the measurement: the budget drops below the core
// count (this process's own threads do not count against it).
TEST(ThreadBudget, AProcessSpinningOnACoreTakesItOut) {
  const long cores = sysconf(_SC_NPROCESSORS_ONLN);
  if (cores < 2) GTEST_SKIP() << "one core: nothing to leave out";
  engine::ThreadBudget budget(static_cast<int>(cores));
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    volatile unsigned long x = 0;
    for (;;) x = x + 1;  // killed by the parent
  }
  // Two sample periods and a margin, so one full interval sees the child spinning.
  std::this_thread::sleep_for(std::chrono::milliseconds(3 * engine::ThreadBudget::kSamplePeriodMs));
  budget.Threads();  // closes the first interval (which may have begun before the fork)
  std::this_thread::sleep_for(std::chrono::milliseconds(3 * engine::ThreadBudget::kSamplePeriodMs));
  const int threads = budget.Threads();
  kill(child, SIGKILL);
  waitpid(child, nullptr, 0);
  EXPECT_LE(threads, cores - 1);
  EXPECT_GE(threads, 1);
}

// A budget made while another process spins starts without that core, before any interval is
// measured: a short call under load does not begin with a thread too many.
TEST(ThreadBudget, TheFirstGuessLeavesOutARunningProcess) {
  const long cores = sysconf(_SC_NPROCESSORS_ONLN);
  if (cores < 2) GTEST_SKIP() << "one core: nothing to leave out";
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    volatile unsigned long x = 0;
    for (;;) x = x + 1;  // killed by the parent
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // the child is running
  engine::ThreadBudget budget(static_cast<int>(cores));
  const int threads = budget.Threads();  // no interval has passed yet: the first guess
  kill(child, SIGKILL);
  waitpid(child, nullptr, 0);
  EXPECT_LE(threads, cores - 1);
  EXPECT_GE(threads, 1);
}

TEST(ThreadBudget, AFixedThreadCountIsUsedAsGiven) {
  ContextOptions o;
  o.quiet = true;
  o.cpu_threads = 2;
  Context c(Backend::kCpu, o);
  EXPECT_EQ(c.cpu_threads(), 2);
}

}  // namespace
}  // namespace vkslam
