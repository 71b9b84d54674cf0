// Synthetic RGB-D sequences for the odometry and SLAM tests: rendered frames with their true
// trajectory.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "vkslam/host/io/trajectory.h"
#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/core/image.h"

namespace vkslam::testing {

struct RgbdSequence {
  std::vector<RgbImage> rgb;
  std::vector<DepthImageU16> depth;
  Trajectory truth;  // T_world_camera of each frame, with its timestamp
  PinholeIntrinsics intrinsics;
};

// A rendered intensity image ([0, 1]) as a grey colour image.
inline RgbImage Grey(const Image<float>& intensity) {
  RgbImage rgb(intensity.width, intensity.height);
  for (size_t i = 0; i < intensity.size(); ++i) {
    const uint8_t g = uint8_t(std::lround(255.0f * std::clamp(intensity.data[i], 0.0f, 1.0f)));
    rgb.data[i] = {g, g, g};
  }
  return rgb;
}

}  // namespace vkslam::testing
