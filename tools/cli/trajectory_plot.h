// Pictures of a trajectory evaluation (`vkslam eval --plot`): an 8-bit RGB image with two
// panels, no text (the command prints the legend and the numbers).
#pragma once

#include <vector>

#include <Eigen/Core>

#include "vkslam/host/io/image_io.h"

namespace vkslam {
namespace tools {

// Left: top view (x right, y up, equal scale) of the ground-truth positions (green) and the
// estimate's (red), each drawn as a polyline in the given order. Right: `errors` over `times`
// (blue), the time axis from the first to the last time, the error axis from 0 to the largest
// error; a grey line at the error RMSE. Image 1200 x 560 on white.
RgbImage PlotTrajectoryEvaluation(const std::vector<Eigen::Vector3d>& ground_truth,
                                  const std::vector<Eigen::Vector3d>& estimate,
                                  const std::vector<double>& times,
                                  const std::vector<double>& errors, double rmse);

}  // namespace tools
}  // namespace vkslam
