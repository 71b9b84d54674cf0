// vkslam-bench section: normals and pyramid kernels on every backend, the PCL / Open3D normals
// on the same frames, their time ratios and angle agreement (bench.h).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bench.h"
#include "vkslam/kernels/image/pyramid.h"

namespace vkslam {
namespace bench {
namespace {

struct KernelSpec {
  std::string name;
  bool is_pyramid = false;
  NormalOptions normal_options;
  PyramidOptions pyramid_options;
};

std::vector<KernelSpec> Kernels(float depth_scale) {
  std::vector<KernelSpec> kernels;
  KernelSpec cross;
  cross.name = "normals-cross";
  cross.normal_options.method = NormalMethod::kCrossProduct;
  cross.normal_options.depth_scale = depth_scale;
  kernels.push_back(cross);
  for (int window : {3, 5, 7}) {
    KernelSpec pca;
    pca.name = "normals-pca" + std::to_string(window);
    pca.normal_options.method = NormalMethod::kCovariance;
    pca.normal_options.window = window;
    pca.normal_options.depth_scale = depth_scale;
    kernels.push_back(pca);
  }
  KernelSpec pyramid;
  pyramid.name = "pyramid-3l";
  pyramid.is_pyramid = true;
  pyramid.pyramid_options.levels = 3;
  kernels.push_back(pyramid);
  return kernels;
}

// Bytes a normals call has to move at minimum: 2 B depth in, 16 B point + 16 B normal + 1 B
// valid out per pixel.
double NormalBytes(int width, int height) { return 35.0 * width * height; }
// Pyramid: 4 B float depth read per input pixel, 4 B written per pixel of every level
// (level 0 is returned as a cleaned copy).
double PyramidBytes(int width, int height, int levels) {
  double bytes = 4.0 * width * height;
  int w = width, h = height;
  for (int level = 0; level < levels; ++level) {
    bytes += 4.0 * w * h;
    w = (w + 1) / 2;
    h = (h + 1) / 2;
  }
  return bytes;
}

struct AngleStats {
  int ours_valid = 0;
  int peer_valid = 0;
  int both_valid = 0;
  double median_deg = NAN;
  double p90_deg = NAN;
  double max_deg = NAN;
  int over_threshold = 0;  // pixels whose angle exceeds the threshold passed in
};

// Sign-insensitive angle between our normal and a peer's (NaN in peer = no normal).
AngleStats CompareToPeer(const NormalMap& ours, const std::vector<float>& peer_xyz,
                         double threshold_deg = 90.0) {
  AngleStats stats;
  std::vector<double> angles;
  const size_t n = ours.valid.size();
  for (size_t i = 0; i < n; ++i) {
    const bool peer_ok = 3 * i + 2 < peer_xyz.size() && std::isfinite(peer_xyz[3 * i]) &&
                         std::isfinite(peer_xyz[3 * i + 1]) && std::isfinite(peer_xyz[3 * i + 2]);
    const bool ours_ok = ours.valid[i] == 1;
    stats.ours_valid += ours_ok;
    stats.peer_valid += peer_ok;
    if (!ours_ok || !peer_ok) continue;
    const Eigen::Vector3d a = ours.normals[i].head<3>().cast<double>();
    const Eigen::Vector3d b(peer_xyz[3 * i], peer_xyz[3 * i + 1], peer_xyz[3 * i + 2]);
    const double norms = a.norm() * b.norm();
    if (norms <= 0) continue;
    const double c = std::min(1.0, std::abs(a.dot(b)) / norms);
    angles.push_back(std::acos(c) * 180.0 / M_PI);
    stats.over_threshold += angles.back() > threshold_deg;
  }
  stats.both_valid = static_cast<int>(angles.size());
  if (!angles.empty()) {
    stats.median_deg = Percentile(angles, 50);
    stats.p90_deg = Percentile(angles, 90);
    stats.max_deg = *std::max_element(angles.begin(), angles.end());
  }
  return stats;
}

std::vector<float> ToXyz(const NormalMap& map) {
  std::vector<float> xyz(3 * map.valid.size(), NAN);
  for (size_t i = 0; i < map.valid.size(); ++i) {
    if (map.valid[i] != 1) continue;
    for (int k = 0; k < 3; ++k) xyz[3 * i + k] = map.normals[i][k];
  }
  return xyz;
}

}  // namespace

json NormalSettings(const NormalOptions& o) {
  json j;
  j["method"] = o.method == NormalMethod::kCrossProduct ? "kCrossProduct" : "kCovariance";
  if (o.method == NormalMethod::kCovariance) {
    j["window"] = o.window;
    j["min_neighbours"] = o.min_neighbours == 0 ? (o.window * o.window + 1) / 2 : o.min_neighbours;
  }
  j["max_depth_jump_ratio"] = o.max_depth_jump_ratio;
  j["depth_scale"] = o.depth_scale;
  j["input"] = "DepthImageU16";
  return j;
}

void Bench::MeasureKernels(const ImplSpec& spec) {
  ContextOptions context_options;
  context_options.quiet = true;
  context_options.cpu_threads = spec.cpu_threads;
  std::unique_ptr<Context> context;
  try {
    context = std::make_unique<Context>(spec.backend, context_options);
  } catch (const std::exception& e) {
    Skip(spec.impl, std::string("Context(") + EnumName(spec.backend) + ") threw: " + e.what());
    return;
  }
  if (context->backend() != spec.backend) {
    Skip(spec.impl, std::string("asked for ") + EnumName(spec.backend) + ", got " +
                        EnumName(context->backend()));
    return;
  }
  const bool is_vulkan = spec.backend == Backend::kVulkan;
  const int threads = is_vulkan ? LavapipeThreads(context->device_name()) : context->cpu_threads();
  std::printf("%s: %s (%s)\n", spec.impl.c_str(), context->device_name().c_str(),
              context->selection_reason().c_str());
  // The host-memory limit only bounds a device that works in host memory (CPU or lavapipe).
  const double limit = (!is_vulkan || threads > 0) ? limits_.Limit(threads) : 0.0;

  for (const DepthFrame& frame : frames_) {
    const DepthImageF32 depth_m = ToMetres(frame.depth, frame.depth_scale);
    for (const KernelSpec& kernel : Kernels(frame.depth_scale)) {
      Record record;
      record.kernel = kernel.name;
      record.impl = spec.impl;
      record.device = context->device_name();
      record.threads = threads;
      record.width = frame.depth.width;
      record.height = frame.depth.height;
      record.warmup = kWarmupCalls;
      record.bandwidth_limit_gb_per_s = limit;
      NormalMap last;
      size_t checksum = 0;
      const int calls = kWarmupCalls + options_.runs;
      try {
        // The returned result is destroyed before the next call, as in a per-frame loop.
        for (int i = 0; i < calls; ++i) {
          const auto start = std::chrono::steady_clock::now();
          if (kernel.is_pyramid) {
            const std::vector<DepthImageF32> levels =
                BuildDepthPyramid(*context, depth_m, kernel.pyramid_options);
            checksum += levels.size();
          } else {
            NormalMap map =
                ComputeNormals(*context, frame.depth, frame.intrinsics, kernel.normal_options);
            checksum += map.valid.size();
            if (i + 1 == calls) last = std::move(map);
          }
          const auto stop = std::chrono::steady_clock::now();
          const double device_ms = context->last_device_time_ms();
          if (i < kWarmupCalls) continue;
          record.wall_ms.push_back(std::chrono::duration<double, std::milli>(stop - start).count());
          if (device_ms >= 0) record.device_ms.push_back(device_ms);
        }
        if (!kernel.is_pyramid) {
          NormalMap reused;
          for (int i = 0; i < calls; ++i) {
            const auto start = std::chrono::steady_clock::now();
            ComputeNormals(*context, frame.depth, frame.intrinsics, kernel.normal_options,
                           &reused);
            const auto stop = std::chrono::steady_clock::now();
            const double device_ms = context->last_device_time_ms();
            if (i < kWarmupCalls) continue;
            record.reuse_wall_ms.push_back(
                std::chrono::duration<double, std::milli>(stop - start).count());
            if (device_ms >= 0) record.reuse_device_ms.push_back(device_ms);
          }
        }
      } catch (const std::exception& e) {
        Skip(spec.impl + " " + kernel.name + Format(" %dx%d", record.width, record.height),
             e.what());
        continue;
      }
      if (checksum == 0) record.note = "empty output";
      if (kernel.is_pyramid) {
        record.bytes_moved =
            PyramidBytes(record.width, record.height, kernel.pyramid_options.levels);
        record.bytes_formula = "4 B/px float depth in + 4 B/px written for each of the levels";
        record.settings = {{"levels", kernel.pyramid_options.levels},
                           {"max_depth_jump_ratio", kernel.pyramid_options.max_depth_jump_ratio},
                           {"input", "DepthImageF32 (converted outside timing)"}};
      } else {
        record.bytes_moved = NormalBytes(record.width, record.height);
        record.bytes_formula = "35 B/px = 2 depth in + 16 point + 16 normal + 1 valid out";
        record.settings = NormalSettings(kernel.normal_options);
        size_t valid = 0;
        for (uint8_t v : last.valid) valid += v == 1;
        record.settings["valid_normals"] = valid;
        if (frame.depth.width == 640 && frame.depth.height == 480) {
          vga_ours_[spec.impl + "/" + kernel.name] = std::move(last);
        }
      }
      if (record.device_ms.size() != record.wall_ms.size() && is_vulkan) {
        record.note = "device timestamps missing for some runs";
        record.device_ms.clear();
      }
      std::printf("  %-14s %4dx%-4d median %8.3f ms%s\n", record.kernel.c_str(), record.width,
                  record.height, Summarize(record.wall_ms).median,
                  record.device_ms.empty()
                      ? ""
                      : Format(" (device %.3f ms)", Summarize(record.device_ms).median).c_str());
      records_.push_back(std::move(record));
    }
  }
}

void Bench::MeasurePeers() {
#ifdef VKSLAM_BENCH_HAVE_PEERS
  if (!options_.peers) {
    Skip("peers", "--no-peers");
    return;
  }
  std::printf("\n== Peers (PCL IntegralImageNormalEstimation: setMaxDepthChangeFactor(%.2f), "
              "setNormalSmoothingSize(%.1f); Open3D EstimateNormals KNN %d, %d runs)\n",
              kPclMaxDepthChangeFactor, kPclNormalSmoothingSize, kOpen3dKnn,
              options_.open3d_runs);
  for (const DepthFrame& frame : frames_) {
    PeerFrame peer_frame;
    peer_frame.width = frame.depth.width;
    peer_frame.height = frame.depth.height;
    peer_frame.depth = frame.depth.data.data();
    peer_frame.depth_scale = frame.depth_scale;
    peer_frame.fx = frame.intrinsics.fx;
    peer_frame.fy = frame.intrinsics.fy;
    peer_frame.cx = frame.intrinsics.cx;
    peer_frame.cy = frame.intrinsics.cy;

    struct Job {
      std::string impl;
      std::string kernel;  // the vkslam kernel it is compared with
    };
    const std::vector<Job> jobs = {{"pcl-ii-avg3dgrad", "normals"},
                                   {"pcl-ii-covariance", "normals"},
                                   {"open3d-knn30", "normals"}};
    for (const Job& job : jobs) {
      PeerResult result;
      try {
        if (job.impl == "pcl-ii-avg3dgrad") {
          result = RunPclIntegralImageNormals(peer_frame, PclMethod::kAverage3dGradient,
                                              kPclMaxDepthChangeFactor, kPclNormalSmoothingSize,
                                              kWarmupCalls, options_.runs);
        } else if (job.impl == "pcl-ii-covariance") {
          result = RunPclIntegralImageNormals(peer_frame, PclMethod::kCovarianceMatrix,
                                              kPclMaxDepthChangeFactor, kPclNormalSmoothingSize,
                                              kWarmupCalls, options_.runs);
        } else {
          result = RunOpen3dKnnNormals(peer_frame, kOpen3dKnn, 1, options_.open3d_runs);
        }
      } catch (const std::exception& e) {
        Skip(job.impl + Format(" %dx%d", peer_frame.width, peer_frame.height), e.what());
        continue;
      }
      Record record;
      record.kernel = job.kernel;
      record.impl = job.impl;
      record.device = "cpu (" + cpu_model_ + ")";
      record.threads = result.threads;
      record.width = peer_frame.width;
      record.height = peer_frame.height;
      record.warmup = result.warmup;
      record.wall_ms = result.wall_ms;
      record.bytes_moved = result.bytes_moved;
      record.bytes_formula = result.bytes_formula;
      record.bandwidth_limit_gb_per_s = limits_.Limit(result.threads);
      record.settings["version"] = result.version;
      for (const auto& kv : result.settings) record.settings[kv.first] = kv.second;
      record.settings["input_points"] = result.input_points;
      record.settings["valid_normals"] = result.valid_normals;
      record.settings["layout_ok"] = result.layout_ok;
      record.settings["layout_check"] = result.layout_check;
      if (job.impl == "open3d-knn30") {
        record.note = Format("fewer runs (%d) because one call takes hundreds of ms",
                             options_.open3d_runs);
      }
      if (!result.layout_ok) {
        std::printf("WARNING %s %dx%d layout check failed: %s\n", job.impl.c_str(),
                    peer_frame.width, peer_frame.height, result.layout_check.c_str());
      }
      std::printf("  %-18s %4dx%-4d median %8.3f ms (%d runs)\n", job.impl.c_str(),
                  record.width, record.height, Summarize(record.wall_ms).median,
                  Summarize(record.wall_ms).count);
      records_.push_back(std::move(record));
      if (peer_frame.width == 640 && peer_frame.height == 480) {
        vga_peers_[job.impl] = std::move(result);
      }
    }
    if (peer_frame.width == 640 && peer_frame.height == 480) {
      // Accuracy-only: PCL with the smallest supports, closest to ours (one untimed call each).
      try {
        vga_peers_["pcl-ii-avg3dgrad-s3"] = RunPclIntegralImageNormals(
            peer_frame, PclMethod::kAverage3dGradient, kPclMaxDepthChangeFactor, 3.0f, 0, 1);
      } catch (const std::exception& e) {
        Skip("pcl-ii-avg3dgrad-s3 (accuracy only)", e.what());
      }
      try {
        vga_peers_["pcl-ii-covariance-s5"] = RunPclIntegralImageNormals(
            peer_frame, PclMethod::kCovarianceMatrix, kPclMaxDepthChangeFactor, 5.0f, 0, 1);
      } catch (const std::exception& e) {
        Skip("pcl-ii-covariance-s5 (accuracy only)", e.what());
      }
    }
  }
#else
  Skip("peers", "built with VKSLAM_BENCH_PEERS=OFF");
#endif
}

void Bench::ReportRatios() {
  struct Pair {
    std::string ours_kernel;
    std::string peer_impl;
  };
  const std::vector<Pair> pairs = {{"normals-cross", "pcl-ii-avg3dgrad"},
                                   {"normals-pca5", "pcl-ii-covariance"},
                                   {"normals-pca5", "open3d-knn30"}};
  const std::vector<std::string> ours_impls = {"vkslam-cpu", "vkslam-cpu-1t", "vkslam-vulkan"};
  bool header = false;
  for (const DepthFrame& frame : frames_) {
    const int width = frame.depth.width;
    for (const Pair& pair : pairs) {
      const Record* peer = Find("normals", pair.peer_impl, width);
      if (peer == nullptr) continue;
      for (const std::string& impl : ours_impls) {
        const Record* ours = Find(pair.ours_kernel, impl, width);
        if (ours == nullptr) continue;
        if (!header) {
          std::printf("\n== Ratios from this run: ours median / peer median (< 1: vkslam "
                      "faster)\n");
          std::printf("(reuse: ours through ComputeNormals(..., NormalMap* out) with one map kept "
                      "across calls; the PCL loop also keeps its output cloud)\n");
          std::printf("%-9s %-32s %-24s %10s %10s %8s %10s %8s\n", "size", "ours (threads)",
                      "peer (threads)", "ours_ms", "peer_ms", "ratio", "reuse_ms", "ratio");
          header = true;
        }
        const double ours_ms = Summarize(ours->wall_ms).median;
        const double peer_ms = Summarize(peer->wall_ms).median;
        const Summary reuse = Summarize(ours->reuse_wall_ms);
        const std::string ours_label =
            Format("%s %s (%d)", impl.c_str(), pair.ours_kernel.c_str(), ours->threads);
        const std::string peer_label = Format("%s (%d)", pair.peer_impl.c_str(), peer->threads);
        std::printf("%-9s %-32s %-24s %10.3f %10.3f %8.3f %10s %8s\n",
                    Format("%dx%d", width, frame.depth.height).c_str(), ours_label.c_str(),
                    peer_label.c_str(), ours_ms, peer_ms, ours_ms / peer_ms,
                    reuse.count > 0 ? Format("%.3f", reuse.median).c_str() : "-",
                    reuse.count > 0 ? Format("%.3f", reuse.median / peer_ms).c_str() : "-");
        ratios_.push_back({{"width", width},
                           {"height", frame.depth.height},
                           {"ours_impl", impl},
                           {"ours_kernel", pair.ours_kernel},
                           {"ours_threads", ours->threads},
                           {"ours_median_ms", ours_ms},
                           {"peer_impl", pair.peer_impl},
                           {"peer_threads", peer->threads},
                           {"peer_median_ms", peer_ms},
                           {"ratio_ours_over_peer", ours_ms / peer_ms},
                           {"ours_reused_output_median_ms", reuse.median},
                           {"ratio_reused_output_over_peer", reuse.median / peer_ms}});
      }
    }
  }
}


void Bench::ReportAccuracy() {
  bool header = false;
  auto print = [&](const std::string& ours, const std::string& other, const AngleStats& s,
                   const std::string& note) {
    if (!header) {
      std::printf("\n== Accuracy at 640x480: angle between normals, degrees, sign-insensitive, "
                  "on pixels both call valid\n");
      std::printf("%-24s %-28s %8s %8s %8s %8s %8s %8s\n", "ours", "vs", "ours_ok", "other_ok",
                  "both", "median", "p90", "max");
      header = true;
    }
    std::printf("%-24s %-28s %8d %8d %8d %8.3f %8.3f %8.3f  %s\n", ours.c_str(), other.c_str(),
                s.ours_valid, s.peer_valid, s.both_valid, s.median_deg, s.p90_deg, s.max_deg,
                note.c_str());
    accuracy_.push_back({{"width", 640},
                         {"height", 480},
                         {"ours", ours},
                         {"other", other},
                         {"ours_valid", s.ours_valid},
                         {"other_valid", s.peer_valid},
                         {"both_valid", s.both_valid},
                         {"median_deg", s.median_deg},
                         {"p90_deg", s.p90_deg},
                         {"max_deg", s.max_deg},
                         {"note", note}});
  };

  // Backend parity on real data (a sanity check beside the timings; the tests own parity).
  for (const std::string kernel : {"normals-cross", "normals-pca5"}) {
    auto cpu = vga_ours_.find("vkslam-cpu/" + kernel);
    auto vk = vga_ours_.find("vkslam-vulkan/" + kernel);
    if (cpu == vga_ours_.end() || vk == vga_ours_.end()) continue;
    int mask_mismatch = 0;
    for (size_t i = 0; i < cpu->second.valid.size(); ++i) {
      mask_mismatch += cpu->second.valid[i] != vk->second.valid[i];
    }
    const double tolerance_deg = kNormalParityMaxAngleRad * 180.0 / M_PI;
    const AngleStats stats = CompareToPeer(cpu->second, ToXyz(vk->second), tolerance_deg);
    print("vkslam-cpu " + kernel, "vkslam-vulkan " + kernel, stats,
          Format("backend parity: %d valid-mask mismatches, %d pixels above the header's "
                 "%.3g deg (kNormalParityMaxAngleRad)",
                 mask_mismatch, stats.over_threshold, tolerance_deg));
  }

#ifdef VKSLAM_BENCH_HAVE_PEERS
  struct Pair {
    std::string ours;
    std::string peer;
    std::string note;
  };
  const std::vector<Pair> pairs = {
      {"normals-cross", "pcl-ii-avg3dgrad", "PCL smoothing 10: averages gradients over ~10x10"},
      {"normals-cross", "pcl-ii-avg3dgrad-s3", "PCL smoothing 3: 3x3 gradient box (untimed)"},
      {"normals-pca5", "pcl-ii-covariance", "PCL smoothing 10: rectangle up to 10x10 vs our 5x5"},
      {"normals-pca5", "pcl-ii-covariance-s5", "PCL smoothing 5: same 5x5 support (untimed)"},
      {"normals-pca5", "open3d-knn30", "Open3D 30 nearest neighbours, unorganized"},
  };
  for (const Pair& pair : pairs) {
    auto ours = vga_ours_.find("vkslam-cpu/" + pair.ours);
    auto peer = vga_peers_.find(pair.peer);
    if (ours == vga_ours_.end() || peer == vga_peers_.end()) continue;
    std::string note = pair.note;
    if (!peer->second.layout_ok) note += "; LAYOUT CHECK FAILED: " + peer->second.layout_check;
    print("vkslam-cpu " + pair.ours, pair.peer, CompareToPeer(ours->second,
          peer->second.normals_xyz), note);
  }
  for (const auto& kv : vga_peers_) {
    if (kv.first.rfind("pcl-", 0) == 0) {
      std::printf("layout %s: %s -> %s\n", kv.first.c_str(), kv.second.layout_check.c_str(),
                  kv.second.layout_ok ? "organized, index v*w+u" : "MISMATCH");
    }
  }
#endif
}
}  // namespace bench
}  // namespace vkslam
