// The pose-graph section of vkslam-bench: OptimizePoseGraph (host/graph/pose_graph_optimizer.h) on
// each benchmark graph of ../shared/data/pose_graphs, from chordal initialisation with SE-Sync's
// isotropic weights (the objective the published global optima refer to) and with the full g2o
// information. Per graph and setting: the median wall time of read + initialise + solve over the
// runs (and each stage), iterations, termination, and the SE-Sync objective reached beside the
// published optimum (data/pose_graphs/README.md, SE-Sync paper Table 2) as a ratio. CPU, Ceres.
// Open3D's GlobalOptimization on the same graphs is not run here yet (it takes minutes per graph
// on this machine).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace vkslam {
namespace bench {

struct PoseGraphBenchOptions {
  std::string folder;  // ../shared/data/pose_graphs
  int runs = 3;        // timed runs per graph and setting (the median is reported)
  int threads = 2;     // Ceres threads
  bool quick = false;  // the small graphs only, one run
};

// Prints the table to stdout; returns it as JSON (the "pose_graph" key of the bench file), or an
// object with "skipped" when the folder holds no graph.
nlohmann::json RunPoseGraphBench(const PoseGraphBenchOptions& options);

}  // namespace bench
}  // namespace vkslam
