// vkslam-bench's nearest-neighbour section (registration_common.h): one-nearest queries within
// a radius, build and query times per implementation.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bench_common.h"
#include "registration_common.h"
#include "vkslam/kernels/search/correspondences.h"
#include "vkslam/kernels/search/spatial_grid.h"
#ifdef VKSLAM_BENCH_HAVE_PEERS
#include "peers/peers_registration.h"
#endif

namespace vkslam {
namespace bench {

using json = nlohmann::json;

json NearestNeighbourSection(const BenchPair& p, const std::vector<std::unique_ptr<Context>>& ours,
                             const std::vector<std::string>& names, int runs) {
  json out = json::array();
  std::printf("\nnearest neighbour, %s: %zu queries into %zu points, radius %.3f m\n",
              p.name.c_str(), p.source.size(), p.target.size(), p.max_distance_m);
  std::printf("%-22s %4s %10s %10s %14s %8s\n", "impl", "thr", "build ms", "query ms", "queries/s",
              "found");
  CorrespondenceOptions c;
  c.max_distance_m = p.max_distance_m;
  // A grid builds its search structure (the CPU's tree, the device's cells) on its first
  // search: a one-point search after the grid counts it in the build time, as the peers' tree
  // builds are.
  const PointCloud one_point = MakePointCloud({p.source.points.front()});
  std::vector<int32_t> reference;
  for (size_t i = 0; i < ours.size(); ++i) {
    Context& context = *ours[i];
    std::vector<double> build, query;
    Correspondences result;
    for (int run = 0; run <= runs; ++run) {
      auto start = Clock::now();
      PointGrid grid(context, p.target, PointGridOptions{p.max_distance_m});
      FindCorrespondences(context, grid, one_point, Eigen::Matrix4f::Identity(), c);
      const double b = MsSince(start);
      start = Clock::now();
      result = FindCorrespondences(context, grid, p.source, Eigen::Matrix4f::Identity(), c);
      const double q = MsSince(start);
      if (run > 0) {
        build.push_back(b);
        query.push_back(q);
      }
    }
    int found = 0;
    for (int32_t j : result.target_index) found += j >= 0;
    if (reference.empty()) reference = result.target_index;
    const double qms = Summarize(query).median;
    const int threads = context.backend() == Backend::kCpu ? context.cpu_threads() : 0;
    std::printf("%-22s %4d %10.2f %10.2f %14.0f %8d\n", names[i].c_str(), threads,
                Summarize(build).median, qms, double(p.source.size()) / (qms * 1e-3), found);
    out.push_back({{"impl", names[i]}, {"threads", threads}, {"build_ms", Summarize(build).median},
                   {"query_ms", qms}, {"queries_per_s", double(p.source.size()) / (qms * 1e-3)},
                   {"found", found}});
  }
#ifdef VKSLAM_BENCH_HAVE_PEERS
  const std::vector<float> s = Flat(p.source.points), t = Flat(p.target.points);
  PeerCloud source{s.data(), p.source.size(), nullptr};
  PeerCloud target{t.data(), p.target.size(), nullptr};
  for (int peer = 0; peer < 2; ++peer) {
    for (PeerLoop loop : {PeerLoop::kSerial, PeerLoop::kOpenMp}) {
      const NearestNeighbourResult r =
          peer == 0 ? RunPclNearestNeighbours(target, source, p.max_distance_m, loop, 0, 1, runs)
                    : RunOpen3dNearestNeighbours(target, source, p.max_distance_m, loop, 0, 1, runs);
      size_t same = 0;
      for (size_t i = 0; i < reference.size() && i < r.index.size(); ++i) same += reference[i] == r.index[i];
      const std::string name = std::string(peer == 0 ? "pcl-kdtreeflann" : "open3d-kdtreeflann") +
                               (loop == PeerLoop::kSerial ? "" : "-omp");
      std::printf("%-22s %4d %10.2f %10.2f %14.0f %8d  (same index as vkslam: %.4f)\n",
                  name.c_str(), r.threads, r.median_build_ms, r.median_query_ms, r.queries_per_s,
                  r.found, reference.empty() ? 0.0 : double(same) / double(reference.size()));
      out.push_back({{"impl", name}, {"threads", r.threads}, {"build_ms", r.median_build_ms},
                     {"query_ms", r.median_query_ms}, {"queries_per_s", r.queries_per_s},
                     {"found", r.found},
                     {"same_index_fraction", reference.empty() ? 0.0 : double(same) / double(reference.size())}});
    }
  }
#endif
  return out;
}

}  // namespace bench
}  // namespace vkslam
