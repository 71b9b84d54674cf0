// The wide-baseline section of vkslam-bench: the dense RGB-D alignment's convergence basin.
//
// Pairs of frames 0.25 to 3 s apart from TUM folders with ground truth (the shared
// tum_fr1_rpy_seg_a and tum_fr1_rpy_mid_15hz: hand-held, mostly rotation, so 1 s apart is a
// median 40-65 degrees there; the shorter gaps find the basin's edge), each aligned once from
// identity, as loop verification, dropped frames and low frame rates need. A pair is recovered
// when the estimate lies within 2 cm and 1 degree of the ground truth's relative pose
// (ComputePoseError), and the solver did not refuse it. Success rates per folder and gap for
// vkslam's three terms (CPU backend; the odometry's defaults, and the wide-baseline presets of
// host/odometry/rgbd_odometry.h) beside Open3D's colour and hybrid odometry on the same pairs
// (when built with peers); the pair's true motion is printed with it.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace vkslam {
namespace bench {

struct WideBaselineBenchOptions {
  std::vector<std::string> folders;                         // TUM folders with groundtruth.txt
  std::vector<double> gaps_s = {0.25, 0.5, 1.0, 2.0, 3.0};  // between the two frames of a pair
  double start_stride_s = 0.5;                              // between the first frames of two pairs
  bool peers = true;                                        // when built with peers
  bool quick = false;  // the 0.5 s gap only, at most 4 pairs per folder
};

// Prints the tables to stdout; returns them as JSON (the "wide_baseline" key of the bench file).
nlohmann::json RunWideBaselineBench(const WideBaselineBenchOptions& options);

}  // namespace bench
}  // namespace vkslam
