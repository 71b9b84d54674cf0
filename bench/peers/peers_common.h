// What the peer implementations share (inline: each peer library compiles its own copy):
// the wall time of a timed part, the median of timed runs, and the check of a borrowed cloud
// (the conventions of peers_registration.h). Plain C++, as the other peer headers.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "peers_registration.h"  // PeerCloud

namespace vkslam {
namespace bench {
namespace peers {

using Clock = std::chrono::steady_clock;

inline double Ms(Clock::time_point start, Clock::time_point stop) {
  return std::chrono::duration<double, std::milli>(stop - start).count();
}

// Mean of the two middle values for an even count; 0 for none.
inline double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

// Throws std::invalid_argument on a null pointer with count > 0, a non-finite point, or (with
// need_points) an empty cloud.
inline void CheckCloud(const PeerCloud& c, const char* what, bool need_points) {
  if (c.count > 0 && c.xyz == nullptr) {
    throw std::invalid_argument(std::string(what) + ": xyz is null with count " +
                                std::to_string(c.count));
  }
  if (need_points && c.count == 0) throw std::invalid_argument(std::string(what) + " is empty");
  for (size_t i = 0; i < 3 * c.count; ++i) {
    if (!std::isfinite(c.xyz[i])) {
      throw std::invalid_argument(std::string(what) + ": point " + std::to_string(i / 3) +
                                  " is not finite");
    }
  }
}

}  // namespace peers
}  // namespace bench
}  // namespace vkslam
