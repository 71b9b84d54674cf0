// The SLAM section of vkslam-bench: RgbdSlam (host/slam/rgbd_slam.h) beside RgbdOdometry alone on
// the same TUM folders (frames decoded beforehand), CPU backend, runs alternating. Per folder:
// milliseconds per frame (median over the runs of total / frames) for the odometry alone, for
// SLAM's Track() on the tracking thread, and for SLAM including the worker's last loops and the
// final optimisation (Finish()); the worker's loop work and optimisation per frame; loops tried,
// accepted and false (an accepted loop more than 5 cm or 3 deg from the ground truth's relative
// pose); ATE and RPE (1 s) without and with loop closure; the ratio SLAM / odometry per frame.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace vkslam {
namespace bench {

struct SlamBenchOptions {
  std::vector<std::string> folders;  // TUM folders with groundtruth.txt
  int runs = 3;                      // per implementation, alternating
  bool quick = false;                // the first 60 frames, one run
};

// Prints the table to stdout; returns it as JSON (the "slam" key of the bench file).
nlohmann::json RunSlamBench(const SlamBenchOptions& options);

}  // namespace bench
}  // namespace vkslam
