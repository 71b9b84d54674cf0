// What `vkslam odometry` and `vkslam slam` share: the optional ground truth of a TUM folder and
// the ATE / RPE lines printed against it.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "vkslam/host/io/trajectory.h"
#include "vkslam/host/io/tum_dataset.h"

namespace vkslam {
namespace tools {

// The folder's groundtruth.txt when it exists; a bad or empty one is a warning on stderr
// (prefixed with `command`) and gives an empty trajectory (no evaluation), never an error.
Trajectory ReadOptionalGroundTruth(const std::string& path, const char* command);

// Prints " ATE rmse .. m  RPE rmse .. m/s .. deg/s  RPE per frame .. m .. deg" (or, for one
// pair, the error of its relative motion) for `estimate` against `ground_truth` (interpolated at
// the estimate's timestamps) without a newline, and stores the figures in *summary
// (ate_rmse_m, rpe_translation_m_per_s, ...). A metric the data cannot give is printed as
// unavailable, with the reason, and listed under summary["unavailable"].
// The files a run over a TUM folder reads (outputs must not overwrite them).
std::vector<std::string> TumFolderInputs(const std::string& folder,
                                         const std::string& associations_path,
                                         const std::vector<TumFrame>& frames);

void PrintTrajectoryErrors(const Trajectory& ground_truth, const Trajectory& estimate,
                           nlohmann::ordered_json* summary);

}  // namespace tools
}  // namespace vkslam
