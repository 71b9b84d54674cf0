// vkslam-bench's registration section (registration_bench.h).
#include "registration_bench.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bench_common.h"
#include "registration_common.h"
#include "vkslam/engine/error.h"
#include "vkslam/kernels/search/spatial_grid.h"
#include "vkslam/host/io/point_cloud_io.h"
#include "vkslam/host/registration/icp_registration.h"
#ifdef VKSLAM_BENCH_HAVE_PEERS
#include "peers/peers_registration.h"
#endif

namespace vkslam {
namespace bench {
namespace {

using json = nlohmann::json;

struct Row {
  std::string pair, impl, method, device;
  int threads = 1;
  double median_ms = 0;
  int iterations = -1;
  double fitness = NAN, rmse = NAN;
  PoseError error;
  // Vulkan only: per registration (medians of the timed runs), the submits (host round trips)
  // and their summed device time; -1 where not measured.
  double submits = -1, device_ms = -1;
};

json RowJson(const Row& r) {
  return {{"pair", r.pair}, {"impl", r.impl}, {"method", r.method}, {"device", r.device},
          {"threads", r.threads}, {"median_ms", r.median_ms}, {"iterations", r.iterations},
          {"fitness", r.fitness}, {"inlier_rmse_m", r.rmse},
          {"rotation_error_deg", r.error.rotation_deg},
          {"translation_error_m", r.error.translation_m}, {"submits", r.submits},
          {"device_ms", r.device_ms}};
}

Row RunOurs(Context& context, const std::string& impl, const BenchPair& p,
            RegistrationMethod method, int runs, DeviceNearestStructure device_nearest) {
  const RegistrationOptions o = PairOptions(p, method, 0.f, device_nearest);
  std::vector<double> ms, submits, device_ms;
  RegistrationResult r;
  for (int run = 0; run <= runs; ++run) {  // run 0: warm-up (pipelines, first touch)
    const Context::DeviceTally before = context.device_tally();
    const auto start = Clock::now();
    r = Register(context, p.source, p.target, p.T_init, o);
    if (run == 0) continue;
    ms.push_back(MsSince(start));
    const Context::DeviceTally after = context.device_tally();
    submits.push_back(double(after.submits - before.submits));
    device_ms.push_back(after.device_ms - before.device_ms);
  }
  Row row;
  if (context.backend() == Backend::kVulkan && !ms.empty()) {
    row.submits = Summarize(submits).median;
    row.device_ms = Summarize(device_ms).median;
  }
  row.pair = p.name;
  row.impl = impl;
  row.method = EnumName(method);
  row.device = context.device_name();
  row.threads = context.backend() == Backend::kCpu ? context.cpu_threads() : 0;
  row.median_ms = Summarize(ms).median;
  row.iterations = r.iterations;
  row.fitness = r.fitness;
  row.rmse = r.inlier_rmse;
  row.error = Compare(p.T_truth, r.T_target_source);
  return row;
}

#ifdef VKSLAM_BENCH_HAVE_PEERS
// A pair as the peers take it: flat float arrays (the target with vkslam's normals), and the
// pair's distance and iteration cap on one thread.
struct PeerPair {
  std::vector<float> s, t, n;
  PeerCloud source, target;
  PeerRegistrationOptions options;
  explicit PeerPair(const BenchPair& p)
      : s(Flat(p.source.points)), t(Flat(p.target.points)), n(Flat(p.target.normals)),
        source{s.data(), p.source.size(), nullptr}, target{t.data(), p.target.size(), n.data()} {
    options.max_correspondence_distance_m = p.max_distance_m;
    options.max_iterations = p.max_iterations;
    options.normals = PeerNormals::kGiven;
    options.threads = 1;
  }
};

Row RunPeer(const BenchPair& p, PeerRegistrationMethod method, int runs) {
  const PeerPair peer(p);
  const PeerCloud& source = peer.source;
  const PeerCloud& target = peer.target;
  PeerRegistrationOptions o = peer.options;
  o.warmup = 1;
  o.runs = runs;
  const bool pcl = method == PeerRegistrationMethod::kPclIcp ||
                   method == PeerRegistrationMethod::kPclGicp;
  const PeerRegistrationResult r = pcl ? RunPclRegistration(source, target, ToPeer(p.T_init), method, o)
                                       : RunOpen3dRegistration(source, target, ToPeer(p.T_init), method, o);
  Row row;
  row.pair = p.name;
  row.impl = pcl ? "pcl" : "open3d";
  row.method = PeerRegistrationMethodName(method);
  row.device = r.version;
  row.threads = r.threads;
  row.median_ms = r.median_ms;
  row.iterations = r.iterations;
  row.fitness = r.fitness;
  row.rmse = r.inlier_rmse;
  row.error = Compare(p.T_truth, FromPeer(r.T_target_source));
  return row;
}

// Point-to-plane on our CPU backend (one thread, and its default threads) against Open3D's
// (one thread), in alternating calls (one untimed round, then `rounds` timed ones): all see the
// same state of this shared machine, whose speed drifts by tens of per cent within a run.
// Reports the medians and the median (and range) of the per-round ratios ours / Open3D.
json InterleavedPointToPlane(const BenchPair& p, int rounds) {
  ContextOptions one;
  one.quiet = true;
  one.cpu_threads = 1;
  Context cpu_one(Backend::kCpu, one);
  ContextOptions all;
  all.quiet = true;
  Context cpu_all(Backend::kCpu, all);
  // CPU only: the device structure does not apply.
  const RegistrationOptions o =
      PairOptions(p, RegistrationMethod::kPointToPlane, 0.f, DeviceNearestStructure::kAuto);
  const PeerPair peer(p);
  PeerRegistrationOptions po = peer.options;
  po.warmup = 0;
  po.runs = 1;
  po.count_iterations = false;
  std::vector<double> one_ms, all_ms, theirs, one_ratio, all_ratio;
  const auto time_ours = [&](Context& context) {
    const auto start = Clock::now();
    Register(context, p.source, p.target, p.T_init, o);
    return MsSince(start);
  };
  for (int round = 0; round <= rounds; ++round) {
    const double one_now = time_ours(cpu_one);
    const double all_now = time_ours(cpu_all);
    const PeerRegistrationResult r = RunOpen3dRegistration(
        peer.source, peer.target, ToPeer(p.T_init), PeerRegistrationMethod::kOpen3dPointToPlane,
        po);
    if (round == 0) continue;  // warm-up
    one_ms.push_back(one_now);
    all_ms.push_back(all_now);
    theirs.push_back(r.median_ms);
    one_ratio.push_back(one_now / r.median_ms);
    all_ratio.push_back(all_now / r.median_ms);
  }
  const double peer_median = Summarize(theirs).median;
  json out = {{"pair", p.name}, {"rounds", rounds}, {"open3d_median_ms", peer_median}};
  const auto report = [&](const char* impl, int threads, const std::vector<double>& ms,
                          const std::vector<double>& ratio) {
    const double median = Summarize(ms).median, ratio_median = Summarize(ratio).median;
    std::printf("  %-16s %-14s %2d thr %8.2f ms  Open3D p2l %8.2f ms  median of round ratios "
                "%.3f (%.3f..%.3f, %d rounds)\n",
                p.name.c_str(), impl, threads, median, peer_median, ratio_median,
                *std::min_element(ratio.begin(), ratio.end()),
                *std::max_element(ratio.begin(), ratio.end()), rounds);
    out[impl] = {{"threads", threads}, {"median_ms", median}, {"median_round_ratio", ratio_median},
                 {"round_ratios", ratio}};
  };
  report("vkslam-cpu-1t", cpu_one.cpu_threads(), one_ms, one_ratio);
  report("vkslam-cpu", cpu_all.cpu_threads(), all_ms, all_ratio);
  return out;
}
#endif

void PrintRows(const std::vector<Row>& rows) {
  std::printf("%-16s %-16s %-28s %4s %10s %6s %8s %11s %10s %10s\n", "pair", "impl", "method",
              "thr", "median ms", "iters", "fitness", "rmse mm", "rot deg", "trans mm");
  for (const Row& r : rows) {
    std::printf("%-16s %-16s %-28s %4d %10.2f %6d %8.4f %11.4f %10.4f %10.3f\n", r.pair.c_str(),
                r.impl.c_str(), r.method.c_str(), r.threads, r.median_ms, r.iterations, r.fitness,
                r.rmse * 1e3, r.error.rotation_deg, r.error.translation_m * 1e3);
  }
  // Where a device ran them: how much of each registration it worked, in how many submits.
  bool header = false;
  for (const Row& r : rows) {
    if (r.submits < 0) continue;
    if (!header) {
      std::printf("device share (per registration, medians of the timed runs): submits, device "
                  "ms of the wall ms\n");
      header = true;
    }
    std::printf("  %-16s %-16s %-5s %4.0f submits, device %8.2f of %8.2f ms (%.0f %%)\n",
                r.pair.c_str(), r.impl.c_str(), r.method.c_str(), r.submits, r.device_ms,
                r.median_ms, r.median_ms > 0 ? 100.0 * r.device_ms / r.median_ms : 0.0);
  }
}

// The whole per-pair job of LiDAR odometry, as small_gicp's benchmark times it: both raw scans
// voxel-downsampled (0.25 m), k-NN normals / covariances, then the registration, all inside
// Register() on one thread. Issue 5 quotes small_gicp's single-thread figure (about 59 ms per
// KITTI pair, HDL-64, about 120k points a scan): not measured here (no KITTI scans), so the
// ratio is also given per input point. The Velodyne pair has about 69k points a scan.
json RawScanPipeline(const std::string& data, int runs) {
  constexpr double kSmallGicpKittiMs = 59.0;
  const std::string dir = data + "/velodyne_pair/";
  PointCloud target = ReadPointCloud(dir + "251370668.pcd");
  PointCloud source = ReadPointCloud(dir + "251371071.pcd");
  target.intensities.clear();
  source.intensities.clear();
  const Eigen::Isometry3d truth = ReadMatrix(dir + "relative.txt");
  ContextOptions one;
  one.quiet = true;
  one.cpu_threads = 1;
  Context cpu(Backend::kCpu, one);
  std::printf("\nLiDAR pair from the raw scans (%zu and %zu points): voxel 0.25 m, k-NN normals / "
              "covariances and registration in one Register() call, vkslam CPU, 1 thread\n",
              source.size(), target.size());
  std::printf("%-6s %10s %6s %9s %9s %14s %20s\n", "method", "median ms", "iter", "rot deg",
              "trans mm", "ms / 100k pts", "/ small_gicp 59 ms");
  json out = json::array();
  const double input_points = double(source.size() + target.size()) / 2.0;
  for (RegistrationMethod m : {RegistrationMethod::kGicp, RegistrationMethod::kPointToPlane}) {
    RegistrationOptions o;
    o.method = m;
    o.scales = {{0.25f, 1.0f, 30}};
    std::vector<double> ms;
    RegistrationResult r;
    for (int run = 0; run <= runs; ++run) {  // run 0: warm-up
      const auto start = Clock::now();
      r = Register(cpu, source, target, Eigen::Isometry3d::Identity(), o);
      if (run > 0) ms.push_back(MsSince(start));
    }
    const double median = Summarize(ms).median;
    const PoseError e = Compare(truth, r.T_target_source);
    const double per_100k = median * 1e5 / input_points;
    std::printf("%-6s %10.2f %6d %9.3f %9.1f %14.2f %20.3f\n", EnumName(m), median, r.iterations,
                e.rotation_deg, 1e3 * e.translation_m, per_100k, median / kSmallGicpKittiMs);
    out.push_back({{"method", EnumName(m)},
                   {"threads", 1},
                   {"median_ms", median},
                   {"iterations", r.iterations},
                   {"rotation_error_deg", e.rotation_deg},
                   {"translation_error_m", e.translation_m},
                   {"ms_per_100k_points", per_100k},
                   {"source_points", source.size()},
                   {"target_points", target.size()},
                   {"ratio_to_small_gicp_kitti_59ms", median / kSmallGicpKittiMs}});
  }
  return out;
}

}  // namespace

json RunRegistrationBench(const RegistrationBenchOptions& options) {
  json out;
  std::vector<std::unique_ptr<Context>> contexts;
  std::vector<std::string> names;
  for (const std::string& b : options.backends) {
    try {
      if (b == "cpu") {
        contexts.push_back(RegistrationContext(Backend::kCpu, 0));
        names.push_back("vkslam-cpu");
        contexts.push_back(RegistrationContext(Backend::kCpu, 1));
        names.push_back("vkslam-cpu-1t");
      } else if (b == "vulkan") {
        contexts.push_back(RegistrationContext(Backend::kVulkan, 0));
        names.push_back("vkslam-vulkan");
        const char* walks =
            NearestSearchWalksTree(*contexts.back(), options.device_nearest) ? "tree" : "grid";
        std::printf("vkslam-vulkan on %s: ICP's nearest search walks the %s\n",
                    contexts.back()->device_name().c_str(), walks);
        out["vulkan_nearest_structure"] = walks;
      }
    } catch (const Error& e) {
      std::printf("SKIP registration on %s: %s\n", b.c_str(), e.what());
    }
  }
  const std::unique_ptr<Context> cpu_one =
      RegistrationContext(Backend::kCpu, 1);
  Context& cpu = *cpu_one;
  std::vector<BenchPair> pairs;
  pairs.push_back(TumPair(cpu, options.test_data));
  if (!options.quick) {
    pairs.push_back(BunnyPair(cpu, options.test_data));
    pairs.push_back(VelodynePair(cpu, options.test_data));
  }
  std::printf("\n== registration (one scale; the same clouds, start, max distance and iteration "
              "cap for every implementation; target normals: vkslam's, given to every p2l)\n");
  for (const BenchPair& p : pairs) {
    std::printf("%s: source %zu points, target %zu points, max distance %.3f m, <= %d "
                "iterations, truth: %s; vkslam target normals (k-NN PCA, 1 thread) %.1f ms\n",
                p.name.c_str(), p.source.size(), p.target.size(), p.max_distance_m,
                p.max_iterations, p.truth.c_str(), p.normals_ms);
  }
  out["nearest_neighbour"] = NearestNeighbourSection(pairs[0], contexts, names, options.runs);

  std::vector<Row> rows;
  for (const BenchPair& p : pairs) {
    for (size_t i = 0; i < contexts.size(); ++i) {
      for (RegistrationMethod m : {RegistrationMethod::kPointToPoint,
                                   RegistrationMethod::kPointToPlane, RegistrationMethod::kGicp}) {
        rows.push_back(
            RunOurs(*contexts[i], names[i], p, m, options.runs, options.device_nearest));
      }
    }
#ifdef VKSLAM_BENCH_HAVE_PEERS
    if (options.peers) {
      for (PeerRegistrationMethod m :
           {PeerRegistrationMethod::kOpen3dPointToPoint, PeerRegistrationMethod::kOpen3dPointToPlane,
            PeerRegistrationMethod::kOpen3dGeneralized, PeerRegistrationMethod::kPclIcp,
            PeerRegistrationMethod::kPclGicp}) {
        try {
          rows.push_back(RunPeer(p, m, options.runs));
        } catch (const std::exception& e) {
          std::printf("SKIP %s on %s: %s\n", PeerRegistrationMethodName(m), p.name.c_str(), e.what());
        }
      }
    }
#endif
  }
  std::printf("\n");
  PrintRows(rows);
  json rows_json = json::array();
  for (const Row& r : rows) rows_json.push_back(RowJson(r));
  out["registrations"] = rows_json;

  // Ratios in this run: ours / Open3D point-to-plane per pair (time), lavapipe / CPU.
  std::printf("\nratios (same run, median times)\n");
  json ratios = json::array();
  auto find = [&](const std::string& pair, const std::string& impl, const std::string& method) {
    for (const Row& r : rows) {
      if (r.pair == pair && r.impl == impl && r.method == method) return &r;
    }
    return static_cast<const Row*>(nullptr);
  };
  for (const BenchPair& p : pairs) {
    const Row* o3d = find(p.name, "open3d", "Open3D ICP point-to-plane");
    for (const std::string& impl : names) {
      const Row* ours = find(p.name, impl, "p2l");
      if (ours && o3d && o3d->median_ms > 0) {
        const double ratio = ours->median_ms / o3d->median_ms;
        std::printf("  %-16s %-14s p2l / Open3D p2l (1 thread): %.3f\n", p.name.c_str(),
                    impl.c_str(), ratio);
        ratios.push_back({{"pair", p.name}, {"ours", impl}, {"peer", "open3d-p2l"}, {"ratio", ratio}});
      }
    }
    const Row* vk = find(p.name, "vkslam-vulkan", "p2l");
    const Row* cpu_row = find(p.name, "vkslam-cpu", "p2l");
    if (vk && cpu_row && cpu_row->median_ms > 0) {
      std::printf("  %-16s lavapipe / CPU p2l: %.3f\n", p.name.c_str(), vk->median_ms / cpu_row->median_ms);
      ratios.push_back({{"pair", p.name}, {"ours", "vkslam-vulkan"}, {"peer", "vkslam-cpu"},
                        {"ratio", vk->median_ms / cpu_row->median_ms}});
    }
  }
  out["ratios"] = ratios;
  if (!options.quick) out["raw_scan_pipeline"] = RawScanPipeline(options.test_data, options.runs);
  {
    // Raw clouds to pose by stage: CPU on 1 and 2 threads (the --busy comparison), vulkan too
    // when asked for.
    std::vector<std::unique_ptr<Context>> stage_contexts;
    std::vector<std::string> stage_names;
    for (const std::string& b : options.backends) {
      try {
        if (b == "cpu") {
          stage_contexts.push_back(RegistrationContext(Backend::kCpu, 1));
          stage_names.push_back("vkslam-cpu-1t");
          stage_contexts.push_back(RegistrationContext(Backend::kCpu, 2));
          stage_names.push_back("vkslam-cpu-2t");
        } else if (b == "vulkan") {
          stage_contexts.push_back(RegistrationContext(Backend::kVulkan, 0));
          stage_names.push_back("vkslam-vulkan");
        }
      } catch (const Error& e) {
        std::printf("SKIP registration stages on %s: %s\n", b.c_str(), e.what());
      }
    }
    std::vector<BenchPair> raw_pairs = {RawTumPair(options.test_data)};
    if (!options.quick) {
      raw_pairs.push_back(RawBunnyPair(options.test_data));
      raw_pairs.push_back(RawVelodynePair(options.test_data));
    }
    out["stages"] = RegistrationStages(raw_pairs, stage_contexts, stage_names, options.runs,
                                       options.device_nearest);
  }
#ifdef VKSLAM_BENCH_HAVE_PEERS
  if (options.peers) {
    const int rounds = std::max(options.runs, 7);
    std::printf("\nvkslam CPU (1 thread; default threads) and Open3D point-to-plane (1 thread), "
                "alternating calls\n");
    json interleaved = json::array();
    for (const BenchPair& p : pairs) interleaved.push_back(InterleavedPointToPlane(p, rounds));
    out["interleaved_p2l"] = interleaved;
  }
#endif
  return out;
}

}  // namespace bench
}  // namespace vkslam

