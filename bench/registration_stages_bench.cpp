// vkslam-bench's registration stages (registration_common.h): from the raw clouds to the pose.
//
// Register() reports only its whole time and one time per scale (downsampling and normals
// included), so the stages are timed here by calling the public kernels in the order Register
// runs them, on the same context, each stage on the previous stage's output:
//   downsample   VoxelDownsample of source and target (0 where the pair keeps its clouds);
//   normals      p2l: the target's k-NN neighbourhoods (PointGrid with cells of the normal
//                radius + FindKNearest) and EstimatePointNormals;
//   covariances  GICP: the same neighbourhoods for both clouds and EstimateGicpCovariances;
//   search       the target's PointGrid with cells of the correspondence distance and a
//                one-point FindCorrespondences (a grid builds its structure on first search);
//   iterations   a Register() on the downsampled clouds (target normals given, no voxel), less
//                the search row (p2l), less the search and covariance rows (GICP: Register
//                recomputes them, having no way to take them): a difference, so noisy;
//   total        an independent Register() call from the raw clouds with the pair's voxel size
//                (what an application pays); stage sum = downsample + normals/covariances +
//                that Register() on the downsampled clouds, to set beside it.
// On Vulkan Register sizes its k-NN and search grids by point density (SearchGrid in
// icp_registration.cpp, not public); the rows here use the plain grids above, so the vulkan
// normals and search rows approximate what Register does there. Medians over `runs` after one
// untimed warm-up run.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bench_common.h"
#include "registration_common.h"
#include "vkslam/host/registration/icp_registration.h"
#include "vkslam/kernels/points/point_normals.h"
#include "vkslam/kernels/points/voxel_downsample.h"
#include "vkslam/kernels/search/correspondences.h"
#include "vkslam/kernels/search/spatial_grid.h"

namespace vkslam {
namespace bench {
namespace {

using json = nlohmann::json;

struct StageTimes {
  std::vector<double> downsample, features, search, register_ms, iterations, sum, total;
};

}  // namespace

json RegistrationStages(const std::vector<BenchPair>& raw_pairs,
                        const std::vector<std::unique_ptr<Context>>& contexts,
                        const std::vector<std::string>& names, int runs,
                        DeviceNearestStructure device_nearest) {
  std::printf(
      "\n== registration stages, raw clouds to pose (one scale; ms, medians of %d runs "
      "after a warm-up; iterations = Register on the downsampled clouds less the stages "
      "it repeats; total = one Register from the raw clouds)\n",
      runs);
  std::printf("%-16s %-14s %3s %-5s %8s %8s %8s %10s %9s %9s %6s %8s %9s\n", "pair", "impl", "thr",
              "meth", "raw pts", "down ms", "norm/cov", "search ms", "iter ms", "sum ms", "iters",
              "total ms", "trans mm");
  json rows = json::array();
  for (const BenchPair& raw : raw_pairs) {
    for (size_t c = 0; c < contexts.size(); ++c) {
      Context& context = *contexts[c];
      for (RegistrationMethod method :
           {RegistrationMethod::kPointToPlane, RegistrationMethod::kGicp}) {
        const bool gicp = method == RegistrationMethod::kGicp;
        StageTimes t;
        RegistrationResult fine, whole;
        size_t source_points = 0, target_points = 0;
        for (int run = 0; run <= runs; ++run) {  // run 0: warm-up (pipelines, first touch)
          auto start = Clock::now();
          PointCloud source = raw.voxel_size_m > 0.f
                                  ? VoxelDownsample(context, raw.source, raw.voxel_size_m)
                                  : raw.source;
          PointCloud target = raw.voxel_size_m > 0.f
                                  ? VoxelDownsample(context, raw.target, raw.voxel_size_m)
                                  : raw.target;
          const double downsample = MsSince(start);

          start = Clock::now();
          if (gicp) {
            EstimateGicpCovariances(
                context, source.points,
                Neighbourhoods(context, source, kPairNormalNeighbours, raw.normal_radius_m));
            EstimateGicpCovariances(
                context, target.points,
                Neighbourhoods(context, target, kPairNormalNeighbours, raw.normal_radius_m));
          } else {
            target.normals =
                EstimatePointNormals(
                    context, target.points,
                    Neighbourhoods(context, target, kPairNormalNeighbours, raw.normal_radius_m))
                    .normals;
          }
          const double features = MsSince(start);

          start = Clock::now();
          {
            const PointGrid grid(context, target, PointGridOptions{raw.max_distance_m});
            CorrespondenceOptions co;
            co.max_distance_m = raw.max_distance_m;
            FindCorrespondences(context, grid, MakePointCloud({source.points.front()}),
                                Eigen::Matrix4f::Identity(), co);
          }
          const double search = MsSince(start);

          RegistrationOptions o = PairOptions(raw, method, 0.f, device_nearest);
          o.normal_neighbours = kPairNormalNeighbours;
          o.normal_radius_m = raw.normal_radius_m;
          start = Clock::now();
          fine = Register(context, source, target, raw.T_init, o);
          const double register_ms = MsSince(start);

          o.scales.front().voxel_size_m = raw.voxel_size_m;
          start = Clock::now();
          whole = Register(context, raw.source, raw.target, raw.T_init, o);
          const double total = MsSince(start);
          source_points = source.size();
          target_points = target.size();
          if (run == 0) continue;
          t.downsample.push_back(downsample);
          t.features.push_back(features);
          t.search.push_back(search);
          t.register_ms.push_back(register_ms);
          t.iterations.push_back(register_ms - search - (gicp ? features : 0.0));
          t.sum.push_back(downsample + features + register_ms);
          t.total.push_back(total);
        }
        const int threads = context.backend() == Backend::kCpu ? context.cpu_threads() : 0;
        const PoseError e = Compare(raw.T_truth, whole.T_target_source);
        const auto m = [](const std::vector<double>& v) { return Summarize(v).median; };
        std::printf("%-16s %-14s %3d %-5s %8zu %8.2f %8.2f %10.2f %9.2f %9.2f %6d %8.2f %9.3f\n",
                    raw.name.c_str(), names[c].c_str(), threads, EnumName(method),
                    raw.source.size(), m(t.downsample), m(t.features), m(t.search), m(t.iterations),
                    m(t.sum), whole.iterations, m(t.total), 1e3 * e.translation_m);
        rows.push_back({{"pair", raw.name},
                        {"impl", names[c]},
                        {"device", context.device_name()},
                        {"threads", threads},
                        {"method", EnumName(method)},
                        {"raw_source_points", raw.source.size()},
                        {"raw_target_points", raw.target.size()},
                        {"voxel_size_m", raw.voxel_size_m},
                        {"source_points", source_points},
                        {"target_points", target_points},
                        {"downsample_ms", m(t.downsample)},
                        {gicp ? "covariances_ms" : "normals_ms", m(t.features)},
                        {"search_structure_ms", m(t.search)},
                        {"register_downsampled_ms", m(t.register_ms)},
                        {"iterations_ms", m(t.iterations)},
                        {"stage_sum_ms", m(t.sum)},
                        {"total_ms", m(t.total)},
                        {"iterations", whole.iterations},
                        {"iterations_downsampled", fine.iterations},
                        {"rotation_error_deg", e.rotation_deg},
                        {"translation_error_m", e.translation_m}});
      }
    }
  }
  return {{"how",
           "public kernels in Register's order (registration_stages_bench.cpp); "
           "iterations_ms is Register on the downsampled clouds less the search (and for "
           "GICP the covariance) stage it repeats; total_ms one Register from raw clouds"},
          {"runs", runs},
          {"rows", rows}};
}

}  // namespace bench
}  // namespace vkslam
