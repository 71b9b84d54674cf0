// vkslam-bench section: pose-graph optimisation on the benchmark graphs (pose_graph_bench.h).
#include "pose_graph_bench.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "bench_common.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/graph/g2o_file.h"
#include "vkslam/host/graph/pose_graph_optimizer.h"

namespace vkslam {
namespace bench {
namespace {

using json = nlohmann::json;

struct BenchGraph {
  const char* file;
  double published_optimum;  // SE-Sync objective's global minimum; 0: none published
  bool small;                // run in --quick
};

// data/pose_graphs/README.md (SE-Sync paper, Table 2).
constexpr BenchGraph kGraphs[] = {
    {"tinyGrid3D.g2o", 0.0, true},
    {"smallGrid3D.g2o", 0.0, true},
    {"sphere2500.g2o", 1.687e3, false},
    {"parking-garage.g2o", 1.263e0, false},
    {"intel.g2o", 5.235e1, false},
    {"manhattan.g2o", 6.432e3, false},
    {"CSAIL.g2o", 3.170e1, false},
    {"city10000.g2o", 6.386e2, false},
    {"MIT.g2o", 0.0, false},
    {"sphere_bignoise_vertex3.g2o", 0.0, false},
};

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

json RunPoseGraphBench(const PoseGraphBenchOptions& options) {
  namespace fs = std::filesystem;
  std::printf(
      "\n== pose graphs (%s; Ceres, %d threads; time = read + initialise + solve, median "
      "of %d runs; objective = SE-Sync's, ratio to the published optimum)\n",
      options.folder.c_str(), options.threads, options.quick ? 1 : options.runs);
  std::printf("%-28s %-22s %6s %6s %9s %8s %8s %8s %5s %-14s %12s %9s\n", "graph", "setting",
              "nodes", "edges", "total s", "read s", "init s", "solve s", "iters", "termination",
              "objective", "/ optimum");
  json rows = json::array();
  for (const BenchGraph& g : kGraphs) {
    if (options.quick && !g.small) continue;
    const fs::path path = fs::path(options.folder) / g.file;
    if (!fs::exists(path)) continue;
    struct Setting {
      const char* name;
      PoseGraphInit init;
      PoseGraphWeighting weighting;
    };
    const Setting settings[] = {
        {"chordal, isotropic", PoseGraphInit::kChordal, PoseGraphWeighting::kIsotropic},
        {"chordal, full", PoseGraphInit::kChordal, PoseGraphWeighting::kFull},
        {"odometry, isotropic", PoseGraphInit::kOdometry, PoseGraphWeighting::kIsotropic},
    };
    for (const Setting& setting : settings) {
      std::vector<double> total, read, init, solve;
      PoseGraphOptimizationResult last;
      size_t nodes = 0, edges = 0;
      try {
        for (int run = 0; run < (options.quick ? 1 : options.runs); ++run) {
          const auto start = std::chrono::steady_clock::now();
          const PoseGraph graph = ReadG2o(path.string());
          read.push_back(SecondsSince(start));
          PoseGraphOptimizerOptions o;
          o.init = setting.init;
          o.weighting = setting.weighting;
          o.num_threads = options.threads;
          last = OptimizePoseGraph(graph, o);
          total.push_back(SecondsSince(start));
          init.push_back(last.init_time_s);
          solve.push_back(last.build_time_s + last.solve_time_s);
          nodes = graph.nodes().size(), edges = graph.edges().size();
        }
      } catch (const Error& e) {
        std::printf("%-28s %-22s skipped: %s\n", g.file, setting.name, e.what());
        continue;
      }
      const double ratio = g.published_optimum > 0 ? last.final_objective / g.published_optimum : 0;
      char ratio_text[32] = "-";
      if (ratio > 0) std::snprintf(ratio_text, sizeof(ratio_text), "%.5f", ratio);
      std::printf("%-28s %-22s %6zu %6zu %9.3f %8.3f %8.3f %8.3f %5d %-14s %12.6e %9s\n", g.file,
                  setting.name, nodes, edges, Summarize(total).median, Summarize(read).median,
                  Summarize(init).median, Summarize(solve).median, last.iterations,
                  EnumName(last.termination), last.final_objective, ratio_text);
      rows.push_back({{"graph", g.file},
                      {"setting", setting.name},
                      {"nodes", nodes},
                      {"edges", edges},
                      {"threads", options.threads},
                      {"median_total_s", Summarize(total).median},
                      {"median_read_s", Summarize(read).median},
                      {"median_init_s", Summarize(init).median},
                      {"median_build_and_solve_s", Summarize(solve).median},
                      {"iterations", last.iterations},
                      {"termination", EnumName(last.termination)},
                      {"initial_objective", last.initial_objective},
                      {"final_objective", last.final_objective},
                      {"published_optimum", g.published_optimum},
                      {"ratio_to_optimum", ratio}});
    }
  }
  if (rows.empty()) return {{"skipped", "no benchmark graph under " + options.folder}};
  return {{"folder", options.folder}, {"rows", rows}};
}

}  // namespace bench
}  // namespace vkslam
