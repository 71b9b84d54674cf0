// vkslam-bench section: pose-graph optimisation on the benchmark graphs (pose_graph_bench.h).
#include "pose_graph_bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "bench_common.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/graph/g2o_file.h"
#include "vkslam/host/graph/pose_graph_optimizer.h"
#include "vkslam/host/graph/sesync_objective.h"
#ifdef VKSLAM_BENCH_HAVE_PEERS
#include "peers/peers_pose_graph.h"
#endif

namespace vkslam {
namespace bench {
namespace {

using json = nlohmann::json;

struct BenchGraph {
  const char* file;
  double published_optimum;  // SE-Sync objective's global minimum; 0: none published
  bool small;                // run in --quick
  // Open3D's max_iteration per pass (3D graphs only), chosen so that one graph takes at most about
  // 30 s on the 2-core bench machine (a dense 6n x 6n system per LM try; bench/README.md).
  int open3d_max_iteration;
};

// data/pose_graphs/README.md (SE-Sync paper, Table 2).
constexpr BenchGraph kGraphs[] = {
    {"tinyGrid3D.g2o", 0.0, true, 100},
    {"smallGrid3D.g2o", 0.0, true, 100},
    {"sphere2500.g2o", 1.687e3, false, 0},
    {"parking-garage.g2o", 1.263e0, false, 2},
    {"intel.g2o", 5.235e1, false, 0},
    {"manhattan.g2o", 6.432e3, false, 0},
    {"CSAIL.g2o", 3.170e1, false, 0},
    {"city10000.g2o", 6.386e2, false, 0},
    {"MIT.g2o", 0.0, false, 0},
    {"sphere_bignoise_vertex3.g2o", 0.0, false, 0},
};

const char kOpen3dSetting[] = "Open3D GlobalOptimization (LM), odometry init";

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

#ifdef VKSLAM_BENCH_HAVE_PEERS
PeerMatrix4 ToPeer(const Eigen::Isometry3d& T) {
  PeerMatrix4 out{};
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) out[size_t(4 * r + c)] = T.matrix()(r, c);
  }
  return out;
}

Eigen::Isometry3d FromPeer(const PeerMatrix4& m) {
  Eigen::Matrix4d out;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) out(r, c) = m[size_t(4 * r + c)];
  }
  return Eigen::Isometry3d(out);
}

// A 3D graph by node index, in the same (g2o) conventions (peers_pose_graph.h).
PeerPoseGraph ToPeer(const PoseGraph& graph) {
  PeerPoseGraph out;
  for (const PoseGraphNode& node : graph.nodes())
    out.T_world_node.push_back(ToPeer(node.T_world_node));
  for (const PoseGraphEdge& e : graph.edges()) {
    PeerPoseGraphEdge p;
    p.from = graph.NodeIndex(e.from_id);
    p.to = graph.NodeIndex(e.to_id);
    p.T_from_to = ToPeer(e.T_from_to);
    for (int r = 0; r < 6; ++r) {
      for (int c = 0; c < 6; ++c) p.information[size_t(6 * r + c)] = e.information(r, c);
    }
    out.edges.push_back(p);
  }
  out.fixed_node = graph.NodeIndex(graph.FixedNodeIds().front());
  return out;
}

// `graph` with Open3D's poses.
PoseGraph WithPoses(PoseGraph graph, const std::vector<PeerMatrix4>& T_world_node) {
  for (size_t i = 0; i < T_world_node.size(); ++i) graph.SetPose(i, FromPeer(T_world_node[i]));
  return graph;
}

json ToJson(const Open3dPoseGraphResult& r) {
  json passes = json::array();
  for (const Open3dPoseGraphPass& p : r.passes) {
    passes.push_back({{"iterations", p.iterations},
                      {"capped", p.capped},
                      {"stop", p.stop},
                      {"initial_residual", p.initial_residual},
                      {"final_residual", p.final_residual},
                      {"iterations_s", p.iterations_s}});
  }
  json settings = json::object();
  for (const auto& s : r.settings) settings[s.first] = s.second;
  return {{"version", r.version},
          {"threads", r.threads},
          {"convert_s", r.convert_s},
          {"optimise_s", r.optimise_s},
          {"optimise_cpu_s", r.optimise_cpu_s},
          {"passes", passes},
          {"settings", settings}};
}

// The conventions of the Open3D mapping (peers_pose_graph.h), checked where the answer is
// known: `graph`'s structure with every measurement made exact from its own poses and the start
// poses perturbed (seeded), so Open3D must return the graph's poses (the fixed node is left
// unperturbed: Open3D's reference_node holds it). A reversed edge direction or a wrong
// composition order would not. The information permutation is checked on the real graphs
// instead (Open3D's initial residual beside twice our full-information Ceres cost).
json Open3dNoiseFreeCheck(const PoseGraph& file_graph, const char* name) {
  PoseGraph truth(3);
  for (const PoseGraphNode& node : file_graph.nodes()) truth.AddNode(node.id, node.T_world_node);
  for (PoseGraphEdge e : file_graph.edges()) {
    e.T_from_to =
        file_graph.Node(e.from_id).T_world_node.inverse() * file_graph.Node(e.to_id).T_world_node;
    truth.AddEdge(e);
  }
  PeerPoseGraph start = ToPeer(truth);
  std::mt19937 rng(24);
  std::normal_distribution<double> noise(0.0, 0.05);  // 0.05 m and 0.05 rad per axis
  for (size_t i = 0; i < start.T_world_node.size(); ++i) {
    if (int(i) == start.fixed_node) continue;
    Eigen::Isometry3d T = FromPeer(start.T_world_node[i]);
    const Eigen::Vector3d w(noise(rng), noise(rng), noise(rng));
    T.linear() = T.linear() * Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    T.translation() += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    start.T_world_node[i] = ToPeer(T);
  }
  Open3dPoseGraphOptions o;
  const Open3dPoseGraphResult r = RunOpen3dGlobalOptimization(start, o);
  double max_t_m = 0.0, max_r_deg = 0.0;
  for (size_t i = 0; i < r.T_world_node.size(); ++i) {
    const Eigen::Isometry3d d =
        truth.nodes()[i].T_world_node.inverse() * FromPeer(r.T_world_node[i]);
    max_t_m = std::max(max_t_m, d.translation().norm());
    max_r_deg = std::max(max_r_deg, Eigen::AngleAxisd(d.linear()).angle() * 180.0 / M_PI);
  }
  std::printf(
      "Open3D convention check (%s, exact measurements, start perturbed by 0.05 m / "
      "0.05 rad per axis): max pose error %.2e m, %.2e deg after %d + %d iterations\n",
      name, max_t_m, max_r_deg, r.passes.empty() ? 0 : r.passes[0].iterations,
      r.passes.size() < 2 ? 0 : r.passes[1].iterations);
  return {{"graph", name},
          {"start_noise", "0.05 m and 0.05 rad per axis, seed 24"},
          {"max_translation_error_m", max_t_m},
          {"max_rotation_error_deg", max_r_deg},
          {"open3d", ToJson(r)}};
}
#endif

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
  json open3d_check = json::object();
#ifdef VKSLAM_BENCH_HAVE_PEERS
  if (options.peers && fs::exists(fs::path(options.folder) / "smallGrid3D.g2o")) {
    try {
      open3d_check = Open3dNoiseFreeCheck(
          ReadG2o((fs::path(options.folder) / "smallGrid3D.g2o").string()), "smallGrid3D.g2o");
    } catch (const std::exception& e) {
      std::printf("Open3D convention check skipped: %s\n", e.what());
      open3d_check = {{"skipped", e.what()}};
    }
  }
#endif
  for (const BenchGraph& g : kGraphs) {
    if (options.quick && !g.small) continue;
    const auto named = [&](const std::vector<std::string>& names) {
      return std::find(names.begin(), names.end(), std::string(g.file)) != names.end();
    };
    if (!options.graphs.empty() && !named(options.graphs)) continue;
    const int open3d_max_iteration = named(options.open3d_uncapped) ? 100 : g.open3d_max_iteration;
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
        // Open3D's like-for-like: it starts from the file's poses and minimises the full cost.
        {"odometry, full", PoseGraphInit::kOdometry, PoseGraphWeighting::kFull},
    };
    std::map<std::string, double> total_s_of;  // per setting, for the Open3D ratios
    // "odometry, full": Ceres' 1/2 sum, beside Open3D's residual (unused without the peers).
    [[maybe_unused]] double full_initial_cost = 0.0;
    [[maybe_unused]] double full_final_cost = 0.0;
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
      total_s_of[setting.name] = Summarize(total).median;
      if (setting.init == PoseGraphInit::kOdometry &&
          setting.weighting == PoseGraphWeighting::kFull) {
        full_initial_cost = last.initial_cost, full_final_cost = last.final_cost;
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
#ifdef VKSLAM_BENCH_HAVE_PEERS
    if (options.peers) {
      json row = {{"graph", g.file}, {"setting", kOpen3dSetting}, {"peer", "open3d"}};
      try {
        const auto start = std::chrono::steady_clock::now();
        const PoseGraph graph = ReadG2o(path.string());
        const double read_s = SecondsSince(start);
        if (graph.dimension() != 3) {
          std::printf("%-28s %-22s Open3D: 3D only\n", g.file, "Open3D LM, odometry");
          row["skipped"] = "Open3D: 3D only (its PoseGraph is SE(3))";
          rows.push_back(row);
          continue;
        }
        Open3dPoseGraphOptions o;
        o.max_iteration = open3d_max_iteration;
        const Open3dPoseGraphResult r = RunOpen3dGlobalOptimization(ToPeer(graph), o);
        const double total_s = SecondsSince(start);
        const double objective = SeSyncObjective(WithPoses(graph, r.T_world_node));
        int iterations = 0;
        bool capped = false;
        double iterations_s = 0.0;
        for (const Open3dPoseGraphPass& p : r.passes) {
          iterations += p.iterations, iterations_s += p.iterations_s, capped |= p.capped;
        }
        const double ratio = g.published_optimum > 0 ? objective / g.published_optimum : 0;
        char ratio_text[32] = "-";
        if (ratio > 0) std::snprintf(ratio_text, sizeof(ratio_text), "%.5f", ratio);
        std::printf("%-28s %-22s %6zu %6zu %9.3f %8.3f %8s %8.3f %5d %-14s %12.6e %9s\n", g.file,
                    "Open3D LM, odometry", graph.nodes().size(), graph.edges().size(), total_s,
                    read_s, "-", r.optimise_s, iterations, capped ? "capped" : "converged",
                    objective, ratio_text);
        // Open3D's residual is sum e^T Omega e, Ceres' cost half that: the initial ones agree
        // when the information blocks are mapped right (to first order in the rotation error).
        const double o3d_initial = r.passes.empty() ? 0.0 : r.passes.front().initial_residual;
        const double o3d_final = r.passes.empty() ? 0.0 : r.passes.back().final_residual;
        std::printf(
            "%-28s   ours / Open3D time: chordal+isotropic %.4f, odometry+full %.4f; "
            "full cost (sum e'We) initial %.6e vs ours %.6e, final %.6e vs ours %.6e; "
            "%.2f s per logged iteration; %d threads, cpu/wall %.2f\n",
            "", total_s_of["chordal, isotropic"] / total_s, total_s_of["odometry, full"] / total_s,
            o3d_initial, 2 * full_initial_cost, o3d_final, 2 * full_final_cost,
            iterations > 0 ? iterations_s / iterations : 0.0, r.threads,
            r.optimise_cpu_s / r.optimise_s);
        row.update({{"nodes", graph.nodes().size()},
                    {"edges", graph.edges().size()},
                    {"runs", 1},
                    {"total_s", total_s},
                    {"read_s", read_s},
                    {"iterations", iterations},
                    {"capped", capped},
                    {"max_iteration_per_pass", open3d_max_iteration},
                    {"final_objective", objective},
                    {"published_optimum", g.published_optimum},
                    {"ratio_to_optimum", ratio},
                    {"open3d_initial_residual", o3d_initial},
                    {"open3d_final_residual", o3d_final},
                    {"ours_odometry_full_initial_cost_x2", 2 * full_initial_cost},
                    {"ours_odometry_full_final_cost_x2", 2 * full_final_cost},
                    {"ours_over_open3d_time",
                     {{"chordal, isotropic", total_s_of["chordal, isotropic"] / total_s},
                      {"odometry, full", total_s_of["odometry, full"] / total_s}}},
                    {"open3d", ToJson(r)}});
      } catch (const std::exception& e) {
        std::printf("%-28s %-22s skipped: %s\n", g.file, "Open3D LM, odometry", e.what());
        row["skipped"] = e.what();
      }
      rows.push_back(row);
    }
#endif
  }
  if (rows.empty()) return {{"skipped", "no benchmark graph under " + options.folder}};
  json out = {{"folder", options.folder}, {"rows", rows}};
  if (!open3d_check.empty()) out["open3d_convention_check"] = open3d_check;
  return out;
}

}  // namespace bench
}  // namespace vkslam
