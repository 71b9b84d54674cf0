// libFuzzer target: ParseTumTrajectory (host/io/trajectory.h) on arbitrary bytes. Only
// vkslam::Error may escape; poses come back finite, with orthonormal rotations and strictly
// increasing timestamps.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/trajectory.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const vkslam::Trajectory trajectory = vkslam::ParseTumTrajectory(data, size, "fuzz.txt");
    for (size_t i = 0; i < trajectory.size(); ++i) {
      const vkslam::StampedPose& p = trajectory[i];
      const Eigen::Matrix3d R = p.T_world_camera.linear();
      if (!std::isfinite(p.timestamp_s) || !p.T_world_camera.matrix().allFinite() ||
          !(R.transpose() * R).isIdentity(1e-6) ||
          (i > 0 && !(p.timestamp_s > trajectory[i - 1].timestamp_s))) {
        __builtin_trap();
      }
    }
  } catch (const vkslam::Error&) {
  }
  return 0;
}
