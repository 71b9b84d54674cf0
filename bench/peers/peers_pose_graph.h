// Peer pose-graph optimisation: Open3D's legacy open3d::pipelines::registration::
// GlobalOptimization (Levenberg-Marquardt) on a 3D pose graph, for the pose-graph section.
//
// Plain C++ on purpose, as peers.h: no Eigen or Open3D type crosses this header, and the
// implementation (peers_open3d_pose_graph.cpp, in vkslam_bench_open3d) never sees vkslam's
// headers and is built without -march=native.
//
// The graph is given in g2o's conventions (those of vkslam's PoseGraph, host/graph/pose_graph.h):
// - nodes by index 0 .. n-1, T_world_node maps node points into the world frame;
// - an edge (from, to) holds T_from_to, the pose of `to` in the frame of `from`
//   (noise-free: T_world_to = T_world_from T_from_to), and the 6x6 information of g2o's error
//   e = log(T_from_to^-1 T_world_from^-1 T_world_to), rows (tx, ty, tz, rx, ry, rz).
// The implementation maps it onto Open3D 0.16's conventions (checked against its
// GlobalOptimization.cpp and with a noise-free graph, see bench/README.md):
// - Open3D's edge residual is X^-1 T_target^-1 T_source (GetMisalignmentVector), so
//   transformation_ X = T_target_source maps source-node points into the target-node frame:
//   target = from, source = to, X = T_from_to. The residual is then g2o's error, in the same
//   (measurement) frame, to first order (Open3D linearises the rotation as the skew part).
// - Open3D orders the residual (rx, ry, rz, tx, ty, tz): the information's two 3x3 blocks swap.
// - Every edge is certain (uncertain_ = false, confidence_ = 1): Open3D's line process
//   (Choi et al. 2015) then never reweights an edge, and its pruning (confidence below
//   edge_prune_threshold, only for uncertain edges) never removes one; preference_loop_closure
//   and max_correspondence_distance only enter through the line process, so they do not matter.
// Matrices are 4x4 row-major (PeerMatrix4 of peers_odometry.h); information row-major 6x6.
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

#include "peers_odometry.h"  // PeerMatrix4

namespace vkslam {
namespace bench {

using PeerMatrix6 = std::array<double, 36>;  // row-major: element (r, c) at [6 * r + c]

struct PeerPoseGraphEdge {
  int from = 0;  // node indices
  int to = 0;
  PeerMatrix4 T_from_to{};
  PeerMatrix6 information{};  // g2o order: translation first, then rotation
};

struct PeerPoseGraph {
  std::vector<PeerMatrix4> T_world_node;  // the start (Open3D has no initialisation of its own)
  std::vector<PeerPoseGraphEdge> edges;
  int fixed_node = 0;  // Open3D's reference_node: moved back to its start pose afterwards
};

struct Open3dPoseGraphOptions {
  // GlobalOptimizationConvergenceCriteria::max_iteration_, per pass (see the result). Open3D's
  // other criteria keep their defaults (relative increment, relative residual decrease, right
  // term and residual below 1e-6; 20 inner LM tries). Must differ from the 20 inner tries,
  // whose log line reads the same.
  int max_iteration = 100;
  int threads = 0;  // omp_set_num_threads for the call; <= 0: OpenMP's default
};

// One GlobalOptimization pass (Open3D runs OptimizePoseGraph twice: before and after pruning).
struct Open3dPoseGraphPass {
  int iterations = 0;             // LM iterations that took a step ("[Iteration k]" debug lines)
  bool capped = false;            // stopped by max_iteration, not by a convergence test
  std::string stop;               // the debug line that stopped it, "" if none was logged
  double initial_residual = 0.0;  // Open3D's own cost sum e^T Omega e (no 1/2), at the start
  double final_residual = 0.0;    // and at the last logged iteration (initial if none)
  double iterations_s = 0.0;      // the logged iterations' own times, summed (Open3D's timer)
};

struct Open3dPoseGraphResult {
  std::vector<PeerMatrix4> T_world_node;  // Open3D's result, by node index
  double convert_s = 0.0;                 // building Open3D's PoseGraph (untimed by a real caller)
  double optimise_s = 0.0;                // GlobalOptimization, wall
  double optimise_cpu_s = 0.0;  // process CPU time over the same call (cpu / wall: threads used)
  std::vector<Open3dPoseGraphPass> passes;
  int threads = 1;  // omp_get_max_threads during the call
  std::string version;
  std::vector<std::pair<std::string, std::string>> settings;  // what was set on Open3D
};

// GlobalOptimization(GlobalOptimizationLevenbergMarquardt) from `graph`'s poses, once. Open3D's
// log is captured at debug level (for the iteration counts) and not printed; the logger's level
// and print function are restored afterwards. Throws std::invalid_argument on an edge index out
// of range, a fixed node out of range or an empty graph.
Open3dPoseGraphResult RunOpen3dGlobalOptimization(const PeerPoseGraph& graph,
                                                  const Open3dPoseGraphOptions& options);

}  // namespace bench
}  // namespace vkslam
