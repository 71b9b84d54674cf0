// Open3D peer: legacy pipelines::registration::GlobalOptimization on a 3D pose graph. Built
// without -march=native into vkslam_bench_open3d (see peers_pose_graph.h for the conventions).
#include <omp.h>
#include <open3d/Open3DConfig.h>
#include <open3d/pipelines/registration/GlobalOptimization.h>
#include <open3d/pipelines/registration/GlobalOptimizationConvergenceCriteria.h>
#include <open3d/pipelines/registration/GlobalOptimizationMethod.h>
#include <open3d/pipelines/registration/PoseGraph.h>
#include <open3d/utility/Logging.h>

#include <cstdlib>
#include <ctime>
#include <stdexcept>
#include <string>

#include "peer_matrix.h"
#include "peers_common.h"
#include "peers_pose_graph.h"

namespace vkslam {
namespace bench {
namespace {

using peers::Clock;
using peers::FromRowMajor;
using peers::Ms;
using peers::ToRowMajor;

// g2o's (t, r) information as Open3D's (r, t): the permutation P swaps the 3x3 blocks, and
// Omega_open3d = P Omega_g2o P^T.
Eigen::Matrix6d ToOpen3dInformation(const PeerMatrix6& g2o) {
  Eigen::Matrix6d out;
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) out((r + 3) % 6, (c + 3) % 6) = g2o[size_t(6 * r + c)];
  }
  return out;
}

// The number after `key` in `line`, or `fallback` when absent.
double NumberAfter(const std::string& line, const char* key, double fallback) {
  const size_t at = line.find(key);
  if (at == std::string::npos) return fallback;
  return std::strtod(line.c_str() + at + std::string(key).size(), nullptr);
}

// Reads GlobalOptimizationLevenbergMarquardt's debug lines (Open3D 0.16,
// GlobalOptimization.cpp): each pass opens with "Optimizing PoseGraph", logs "[Initial ]
// residual : r", one "[Iteration k] residual : r" per accepted step, and the check that stopped
// it ("Reached maximum number of iterations (n)", "Delta.norm() < ...", ...).
class PassLog {
 public:
  explicit PassLog(int max_iteration) : max_iteration_(max_iteration) {}

  void Add(const std::string& line) {
    if (line.find("Invalid PoseGraph") != std::string::npos) warning_ = Trimmed(line);
    if (line.find("Optimizing PoseGraph") != std::string::npos) {
      passes_.emplace_back();
      return;
    }
    if (passes_.empty()) return;
    Open3dPoseGraphPass& pass = passes_.back();
    if (line.find("[Initial") != std::string::npos) {
      pass.initial_residual = NumberAfter(line, "residual : ", 0.0);
      pass.final_residual = pass.initial_residual;
    } else if (line.find("[Iteration") != std::string::npos) {
      ++pass.iterations;
      pass.final_residual = NumberAfter(line, "residual : ", pass.final_residual);
      pass.iterations_s += NumberAfter(line, "time : ", 0.0);
    } else if (line.find("Reached maximum number of iterations") != std::string::npos) {
      pass.stop = Trimmed(line);
      // The same words for the inner LM tries; only the outer cap has max_iteration.
      if (int(NumberAfter(line, "iterations (", -1)) == max_iteration_) pass.capped = true;
    } else if (line.find(" < ") != std::string::npos &&
               line.find("total time") == std::string::npos) {
      pass.stop = Trimmed(line);
    }
  }
  const std::vector<Open3dPoseGraphPass>& passes() const { return passes_; }
  const std::string& warning() const { return warning_; }

 private:
  static std::string Trimmed(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    const size_t tag = s.find("] ");  // "[Open3D DEBUG] "
    return tag != std::string::npos && s.rfind("[Open3D", 0) == 0 ? s.substr(tag + 2) : s;
  }
  int max_iteration_;
  std::vector<Open3dPoseGraphPass> passes_;
  std::string warning_;
};

}  // namespace

Open3dPoseGraphResult RunOpen3dGlobalOptimization(const PeerPoseGraph& graph,
                                                  const Open3dPoseGraphOptions& options) {
  namespace reg = open3d::pipelines::registration;
  const int n = int(graph.T_world_node.size());
  if (n == 0) throw std::invalid_argument("Open3D pose-graph peer: no nodes");
  if (graph.fixed_node < 0 || graph.fixed_node >= n) {
    throw std::invalid_argument("Open3D pose-graph peer: fixed_node " +
                                std::to_string(graph.fixed_node) + " out of range");
  }
  Open3dPoseGraphResult result;
  result.version = "Open3D " OPEN3D_VERSION;

  const auto convert_start = Clock::now();
  reg::PoseGraph pose_graph;
  pose_graph.nodes_.reserve(size_t(n));
  for (const PeerMatrix4& T : graph.T_world_node) pose_graph.nodes_.emplace_back(FromRowMajor(T));
  pose_graph.edges_.reserve(graph.edges.size());
  for (const PeerPoseGraphEdge& e : graph.edges) {
    if (e.from < 0 || e.from >= n || e.to < 0 || e.to >= n) {
      throw std::invalid_argument("Open3D pose-graph peer: edge " + std::to_string(e.from) +
                                  " -> " + std::to_string(e.to) + " out of range");
    }
    // target = from, source = to: X = T_target_source = T_from_to (peers_pose_graph.h).
    pose_graph.edges_.emplace_back(e.to, e.from, FromRowMajor(e.T_from_to),
                                   ToOpen3dInformation(e.information), /*uncertain=*/false,
                                   /*confidence=*/1.0);
  }
  result.convert_s = Ms(convert_start, Clock::now()) / 1e3;

  const reg::GlobalOptimizationConvergenceCriteria criteria(options.max_iteration);
  // edge_prune_threshold 0: nothing could be pruned even if an edge were uncertain.
  const reg::GlobalOptimizationOption option(/*max_correspondence_distance=*/0.075,
                                             /*edge_prune_threshold=*/0.0,
                                             /*preference_loop_closure=*/1.0,
                                             /*reference_node=*/graph.fixed_node);
  result.settings = {
      {"method", "GlobalOptimizationLevenbergMarquardt"},
      {"max_iteration", std::to_string(criteria.max_iteration_) + " per pass (2 passes)"},
      {"max_iteration_lm", std::to_string(criteria.max_iteration_lm_)},
      {"min_relative_increment", "1e-6 (default)"},
      {"min_relative_residual_increment", "1e-6 (default)"},
      {"edges", "all uncertain_ = false, confidence_ = 1 (no line process, no pruning)"},
      {"edge_prune_threshold", "0"},
      {"reference_node", std::to_string(graph.fixed_node)},
      {"init", "the graph's poses"}};

  const int previous_threads = omp_get_max_threads();
  if (options.threads > 0) omp_set_num_threads(options.threads);
  result.threads = omp_get_max_threads();

  open3d::utility::Logger& logger = open3d::utility::Logger::GetInstance();
  const open3d::utility::VerbosityLevel level = logger.GetVerbosityLevel();
  PassLog log(criteria.max_iteration_);
  logger.SetPrintFunction([&log](const std::string& line) { log.Add(line); });
  logger.SetVerbosityLevel(open3d::utility::VerbosityLevel::Debug);
  const auto restore = [&] {
    logger.SetVerbosityLevel(level);
    logger.ResetPrintFunction();
    omp_set_num_threads(previous_threads);
  };
  try {
    const std::clock_t cpu_start = std::clock();
    const auto start = Clock::now();
    reg::GlobalOptimization(pose_graph, reg::GlobalOptimizationLevenbergMarquardt(), criteria,
                            option);
    result.optimise_s = Ms(start, Clock::now()) / 1e3;
    result.optimise_cpu_s = double(std::clock() - cpu_start) / CLOCKS_PER_SEC;
  } catch (...) {
    restore();
    throw;
  }
  restore();

  // An invalid graph (not connected, an edge out of range) returns unchanged with a warning.
  result.passes = log.passes();
  if (result.passes.empty()) {
    throw std::runtime_error(
        "Open3D pose-graph peer: GlobalOptimization did not run (" +
        (log.warning().empty() ? std::string("no reason logged") : log.warning()) + ")");
  }
  result.T_world_node.reserve(size_t(n));
  for (const reg::PoseGraphNode& node : pose_graph.nodes_) {
    result.T_world_node.push_back(ToRowMajor(node.pose_));
  }
  return result;
}

}  // namespace bench
}  // namespace vkslam
