// The pose-graph section of vkslam-bench: OptimizePoseGraph (host/graph/pose_graph_optimizer.h) on
// each benchmark graph of ../shared/data/pose_graphs, from chordal initialisation with SE-Sync's
// isotropic weights (the objective the published global optima refer to) and with the full g2o
// information. Per graph and setting: the median wall time of read + initialise + solve over the
// runs (and each stage), iterations, termination, and the SE-Sync objective reached beside the
// published optimum (data/pose_graphs/README.md, SE-Sync paper Table 2) as a ratio. CPU, Ceres.
// With the peers, Open3D's GlobalOptimization (peers/peers_pose_graph.h) runs on the same 3D
// graphs from the file's poses, capped in iterations, and its poses are scored by the same
// objective.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace vkslam {
namespace bench {

struct PoseGraphBenchOptions {
  std::string folder;  // ../shared/data/pose_graphs
  int runs = 3;        // timed runs per graph and setting (the median is reported)
  int threads = 2;     // Ceres threads
  bool quick = false;  // the small graphs only, one run
  // Open3D's GlobalOptimization on the 3D graphs (built with VKSLAM_BENCH_PEERS; --no-peers
  // leaves it out): one run each, capped per graph (pose_graph_bench.cpp, kGraphs).
  bool peers = true;
  // Only these graphs (file names, e.g. "sphere2500.g2o"); empty: all of kGraphs.
  std::vector<std::string> graphs;
  // These graphs run Open3D without the cap, at its default 100 iterations per pass (minutes:
  // sphere2500 took 267-281 s here).
  std::vector<std::string> open3d_uncapped;
};

// Prints the table to stdout; returns it as JSON (the "pose_graph" key of the bench file), or an
// object with "skipped" when the folder holds no graph.
nlohmann::json RunPoseGraphBench(const PoseGraphBenchOptions& options);

}  // namespace bench
}  // namespace vkslam
