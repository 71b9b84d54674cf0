#include <dirent.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "vkslam/engine/cpu/thread_budget_internal.h"

namespace vkslam::engine {

int ThreadsBesideOtherLoad(int max_threads, int cores, double other_busy_cores) {
  const int busy = std::isfinite(other_busy_cores)
                       ? static_cast<int>(std::floor(std::max(0.0, other_busy_cores) + 0.5))
                       : 0;
  return std::max(1, std::min(max_threads, cores - busy));
}

namespace {

// Runnable tasks of other processes right now: /proc/loadavg's running count minus this
// process's own threads in state R (which include the caller and any OpenMP thread still
// spinning). -1 where /proc cannot be read.
int OtherRunnableTasks() {
  std::FILE* loadavg = std::fopen("/proc/loadavg", "r");
  if (loadavg == nullptr) return -1;
  int running = 0;
  const int read = std::fscanf(loadavg, "%*f %*f %*f %d/", &running);
  std::fclose(loadavg);
  if (read != 1) return -1;
  DIR* tasks = opendir("/proc/self/task");
  if (tasks == nullptr) return -1;
  int own = 0;
  while (const dirent* entry = readdir(tasks)) {
    if (entry->d_name[0] == '.') continue;
    char path[320];
    std::snprintf(path, sizeof(path), "/proc/self/task/%s/stat", entry->d_name);
    std::FILE* stat = std::fopen(path, "r");
    if (stat == nullptr) continue;
    char line[512];
    const size_t n = std::fread(line, 1, sizeof(line) - 1, stat);
    std::fclose(stat);
    line[n] = '\0';
    const char* close = std::strrchr(line, ')');  // the state follows the command name
    if (close != nullptr && close[1] == ' ' && close[2] == 'R') ++own;
  }
  closedir(tasks);
  return std::max(0, running - own);
}

}  // namespace

ThreadBudget::ThreadBudget(int max_threads)
    : max_threads_(std::max(1, max_threads)),
      cores_(static_cast<int>(std::max(1L, sysconf(_SC_NPROCESSORS_ONLN)))),
      threads_(max_threads_) {
  if (max_threads_ == 1) return;
  if (!Take(&last_)) {
    last_.wall_ms = -1;
    return;
  }
  // Until the first interval is measured: every other runnable task is taken to keep a core.
  const int others = OtherRunnableTasks();
  if (others > 0) threads_ = ThreadsBesideOtherLoad(max_threads_, cores_, others);
}

bool ThreadBudget::Take(Sample* sample) {
  std::FILE* stat = std::fopen("/proc/stat", "r");
  if (stat == nullptr) return false;
  unsigned long long v[8] = {};
  const int read = std::fscanf(stat, "cpu %llu %llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1],
                               &v[2], &v[3], &v[4], &v[5], &v[6], &v[7]);
  std::fclose(stat);
  if (read != 8) return false;
  // user nice system idle iowait irq softirq steal
  sample->busy_ticks = v[0] + v[1] + v[2] + v[5] + v[6] + v[7];
  sample->all_ticks = sample->busy_ticks + v[3] + v[4];

  std::FILE* self = std::fopen("/proc/self/stat", "r");
  if (self == nullptr) return false;
  // Fields 14 and 15 (utime, stime) follow the command name, which may contain spaces: skip
  // to the last ')'.
  char line[1024];
  const size_t n = std::fread(line, 1, sizeof(line) - 1, self);
  std::fclose(self);
  line[n] = '\0';
  const char* p = line;
  for (const char* q = line; *q != '\0'; ++q) {
    if (*q == ')') p = q + 1;
  }
  unsigned long long utime = 0, stime = 0;
  if (std::sscanf(p, " %*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %llu %llu", &utime,
                  &stime) != 2) {
    return false;
  }
  sample->own_ticks = utime + stime;
  sample->wall_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                        std::chrono::steady_clock::now().time_since_epoch())
                        .count();
  return true;
}

int ThreadBudget::Threads() {
  if (max_threads_ == 1 || last_.wall_ms < 0) return threads_;
  const int64_t now = std::chrono::duration_cast<std::chrono::milliseconds>(
                          std::chrono::steady_clock::now().time_since_epoch())
                          .count();
  if (now - last_.wall_ms < kSamplePeriodMs) return threads_;
  Sample sample;
  if (!Take(&sample)) return threads_;
  const double all = double(sample.all_ticks - last_.all_ticks);
  if (all > 0.0) {
    const double per_core = all / cores_;  // ticks one core had in the interval
    const double busy = double(sample.busy_ticks - last_.busy_ticks);
    const double own = double(sample.own_ticks - last_.own_ticks);
    threads_ = ThreadsBesideOtherLoad(max_threads_, cores_, (busy - own) / per_core);
    last_ = sample;
  }
  return threads_;
}

}  // namespace vkslam::engine
