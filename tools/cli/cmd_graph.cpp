// `vkslam graph optimize`: a g2o pose graph (host/graph/g2o_file.h) optimised on Ceres
// (host/graph/pose_graph_optimizer.h) and written back as g2o, with the costs, the SE-Sync
// objective and the time of each stage.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_checks.h"
#include "commands.h"
#include "json_file.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/graph/g2o_file.h"
#include "vkslam/host/graph/pose_graph.h"
#include "vkslam/host/graph/pose_graph_optimizer.h"

namespace vkslam {
namespace tools {
namespace {

using Json = nlohmann::ordered_json;

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

PoseGraphOptimizerOptions OptionsOf(const GraphArgs& args) {
  PoseGraphOptimizerOptions o;
  o.init = ParseEnum<PoseGraphInit>(args.init);
  o.weighting = ParseEnum<PoseGraphWeighting>(args.weighting);
  o.loop_loss = ParseEnum<PoseGraphLoss>(args.loop_loss);
  RequireFlag(args.loop_loss_scale > 0.0 && std::isfinite(args.loop_loss_scale),
              "--loop-loss-scale", args.loop_loss_scale, "must be finite and > 0");
  o.loop_loss_scale = args.loop_loss_scale;
  RequireFlag(args.max_iterations >= 0, "--max-iterations", args.max_iterations, "must be >= 0");
  o.max_iterations = args.max_iterations;
  RequireFlag(args.threads >= 1 && args.threads <= 256, "--threads", args.threads,
              "must be in [1, 256]");
  o.num_threads = args.threads;
  return o;
}

}  // namespace

int RunGraphCommand(const GraphArgs& args) {
  const PoseGraphOptimizerOptions options = OptionsOf(args);
  CheckInputIsNotDirectory(args.in_path, "graph file");
  OutputFiles outputs({args.in_path});
  outputs.Add(args.out_path, "--out");
  outputs.Add(args.json_path, "--json");

  const auto read_start = std::chrono::steady_clock::now();
  const PoseGraph graph = ReadG2o(args.in_path);
  const double read_s = SecondsSince(read_start);
  size_t loops = 0;
  for (const PoseGraphEdge& e : graph.edges()) loops += e.kind() == PoseGraphEdgeKind::kLoop;
  std::fprintf(stderr,
               "vkslam graph optimize: %s: %dD, %zu nodes, %zu edges (%zu odometry, %zu "
               "loop), read in %.3f s; init %s, weighting %s, loop loss %s\n",
               args.in_path.c_str(), graph.dimension(), graph.nodes().size(), graph.edges().size(),
               graph.edges().size() - loops, loops, read_s, args.init.c_str(),
               args.weighting.c_str(), args.loop_loss.c_str());

  const PoseGraphOptimizationResult result = OptimizePoseGraph(graph, options);
  if (result.termination == PoseGraphTermination::kFailed) {
    ThrowInvalidArgument("the solver failed on '" + args.in_path + "' (" + result.message +
                         "); nothing written");
  }
  const auto write_start = std::chrono::steady_clock::now();
  if (!args.out_path.empty()) WriteG2o(result.graph, args.out_path);
  const double write_s = args.out_path.empty() ? 0.0 : SecondsSince(write_start);

  std::printf("nodes %zu  edges %zu  (odometry %zu, loop %zu)  dimension %d\n",
              graph.nodes().size(), graph.edges().size(), graph.edges().size() - loops, loops,
              graph.dimension());
  std::printf("cost (Ceres, 1/2 sum r^2)   initial %.6e  final %.6e\n", result.initial_cost,
              result.final_cost);
  std::printf("SE-Sync objective           input %.6e  initial %.6e  final %.6e\n",
              result.input_objective, result.initial_objective, result.final_objective);
  std::printf("iterations %d  termination %s\n", result.iterations, EnumName(result.termination));
  std::printf("time s  read %.3f  init %.3f  build %.3f  solve %.3f  write %.3f  total %.3f\n",
              read_s, result.init_time_s, result.build_time_s, result.solve_time_s, write_s,
              read_s + result.init_time_s + result.build_time_s + result.solve_time_s + write_s);
  if (!args.json_path.empty()) {
    const Json json{{"input", args.in_path},
                    {"output", args.out_path},
                    {"dimension", graph.dimension()},
                    {"nodes", graph.nodes().size()},
                    {"edges", graph.edges().size()},
                    {"loop_edges", loops},
                    {"init", args.init},
                    {"weighting", args.weighting},
                    {"loop_loss", args.loop_loss},
                    {"loop_loss_scale", options.loop_loss_scale},
                    {"threads", options.num_threads},
                    {"initial_cost", result.initial_cost},
                    {"final_cost", result.final_cost},
                    {"input_objective", result.input_objective},
                    {"initial_objective", result.initial_objective},
                    {"final_objective", result.final_objective},
                    {"iterations", result.iterations},
                    {"termination", EnumName(result.termination)},
                    {"message", result.message},
                    {"time_s",
                     {{"read", read_s},
                      {"init", result.init_time_s},
                      {"build", result.build_time_s},
                      {"solve", result.solve_time_s},
                      {"write", write_s}}}};
    WriteJsonFile(args.json_path, json);
  }
  outputs.Commit();
  return 0;
}

}  // namespace tools
}  // namespace vkslam
