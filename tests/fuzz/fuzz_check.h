// What every fuzz target checks on a cloud a reader returned: the PointCloud layout rules
// (attribute arrays empty or one entry per point, width x height = size), so that no input can
// make a reader hand the kernels an inconsistent cloud. A broken rule aborts the fuzzer.
// Values (NaN points, colours outside [0, 1]) are the kernels' business (CheckPointCloud).
#pragma once

#include <cstddef>

#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam::fuzz {

inline void CheckLayout(const PointCloud& cloud) {
  const size_t n = cloud.size();
  const bool ok = (cloud.normals.empty() || cloud.normals.size() == n) &&
                  (cloud.colours.empty() || cloud.colours.size() == n) &&
                  (cloud.intensities.empty() || cloud.intensities.size() == n) &&
                  cloud.width >= 0 && cloud.height >= 1 &&
                  size_t(cloud.width) * size_t(cloud.height) == n;
  if (!ok) __builtin_trap();
}

}  // namespace vkslam::fuzz
