// vkslam-bench section: plane extraction on a real and a synthetic VGA frame, vkslam per
// backend against PCL and Open3D, with partition quality (bench.h); and the PCL plane fixtures
// of --dump-pcl-planes.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "bench.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/io/atomic_file.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/planes/plane_extraction.h"
#include "vkslam/host/synthetic/synthetic_scene.h"
#include "vkslam/kernels/core/camera.h"
// The shared frames of the plane tests and their reader (header-only), for DumpPclPlanes.
#include "../tests/support/shared_plane_frames.h"

namespace vkslam {
namespace bench {
namespace {

// --- Plane extraction ----------------------------------------------------------------------

// The synthetic room of the plane rows: a 5.2 x 4.4 x 2.8 m room, a 0.7 m box on the floor, a
// five-step staircase climbing away from the camera and a thin slab tilted by 0.4 rad, seen
// from a fixed pose at 640x480 with TUM fr1 intrinsics and Kinect axial noise (fixed seed).
PlaneFrame MakeSyntheticRoomFrame() {
  SyntheticScene scene;
  scene.AddRoom({0.0, 0.0, 1.4}, {2.6, 2.2, 1.4});
  scene.AddBox({0.3, 1.2, 0.35}, {0.35, 0.3, 0.35});
  Eigen::Isometry3d T_world_stairs = Eigen::Isometry3d::Identity();
  T_world_stairs.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T_world_stairs.translation() = Eigen::Vector3d(-0.9, -0.4, 0.0);
  scene.AddStaircase(T_world_stairs, 5, 0.17, 0.28, 0.9);
  scene.AddTiltedSlab({1.0, 0.1, 0.6}, {0.4, 0.3, 0.03}, 0.4, 0.3);
  RenderOptions render;
  render.width = 640;
  render.height = 480;
  render.depth_scale = 5000.0;
  render.depth_noise = DepthNoise::kKinect;
  const Eigen::Isometry3d T_world_camera = LookAt({0.2, -1.9, 1.6}, {-0.1, 1.0, 0.5});
  const RenderedFrame rendered = Render(scene, T_world_camera, TumFreiburg1Intrinsics(), render);
  PlaneFrame out;
  out.name = "synth";
  out.frame.depth = rendered.depth;
  out.frame.intrinsics = rendered.intrinsics;
  out.frame.depth_scale = float(rendered.depth_scale);
  out.frame.source = "synthetic room + box + staircase + tilted slab (bench_main.cpp "
                     "MakeSyntheticRoomFrame), Kinect noise, seed " + std::to_string(render.seed);
  out.truth = rendered.plane_id.data;
  for (size_t i = 0; i < out.truth.size(); ++i) {
    if (rendered.depth.data[i] == 0) out.truth[i] = 0;
  }
  out.description = out.frame.source;
  return out;
}

// Pixels per label (index = label).
std::vector<int64_t> LabelSizes(const std::vector<uint16_t>& labels) {
  std::vector<int64_t> sizes(65536, 0);
  for (uint16_t l : labels) ++sizes[l];
  return sizes;
}

int CountLabelsAtLeast(const std::vector<uint16_t>& labels, int64_t min_pixels) {
  const std::vector<int64_t> sizes = LabelSizes(labels);
  int count = 0;
  for (size_t l = 1; l < sizes.size(); ++l) count += sizes[l] >= min_pixels;
  return count;
}

// For every reference label with at least min_pixels pixels, the best intersection over union
// |R ∩ C| / |R ∪ C| over the candidate labels (0 excluded on both sides; a candidate may be the
// best match of several references). 0 where no candidate overlaps.
struct OverlapStats {
  int reference_planes = 0;
  std::vector<int> reference_labels;
  std::vector<double> best_iou;
  double mean_iou = NAN;
  double min_iou = NAN;
};
OverlapStats BestOverlap(const std::vector<uint16_t>& reference,
                         const std::vector<uint16_t>& candidate, int64_t min_pixels) {
  OverlapStats stats;
  if (reference.size() != candidate.size()) return stats;
  const std::vector<int64_t> reference_size = LabelSizes(reference);
  const std::vector<int64_t> candidate_size = LabelSizes(candidate);
  std::unordered_map<uint32_t, int64_t> intersection;
  for (size_t i = 0; i < reference.size(); ++i) {
    if (reference[i] != 0 && candidate[i] != 0) {
      ++intersection[(uint32_t(reference[i]) << 16) | candidate[i]];
    }
  }
  std::vector<double> best(65536, 0.0);
  for (const auto& kv : intersection) {
    const uint16_t r = uint16_t(kv.first >> 16), c = uint16_t(kv.first & 0xffff);
    const double iou = double(kv.second) /
                       double(reference_size[r] + candidate_size[c] - kv.second);
    best[r] = std::max(best[r], iou);
  }
  double sum = 0;
  for (size_t r = 1; r < reference_size.size(); ++r) {
    if (reference_size[r] < min_pixels) continue;
    stats.reference_labels.push_back(int(r));
    stats.best_iou.push_back(best[r]);
    sum += best[r];
    stats.min_iou = std::isnan(stats.min_iou) ? best[r] : std::min(stats.min_iou, best[r]);
  }
  stats.reference_planes = int(stats.best_iou.size());
  if (!stats.best_iou.empty()) stats.mean_iou = sum / double(stats.best_iou.size());
  return stats;
}

json OverlapJson(const OverlapStats& s, const std::string& reference) {
  json per_plane = json::array();
  for (size_t k = 0; k < s.best_iou.size(); ++k) {
    per_plane.push_back({{"reference_label", s.reference_labels[k]}, {"best_iou", s.best_iou[k]}});
  }
  return {{"reference", reference},
          {"reference_min_pixels", kPlaneQualityMinPixels},
          {"reference_planes", s.reference_planes},
          {"mean_iou", s.mean_iou},
          {"min_iou", s.min_iou},
          {"per_reference_plane", per_plane}};
}

// Medians per stage over runs, in the order of the first run.
std::vector<std::pair<std::string, double>> StageMedians(
    const std::vector<std::vector<std::pair<std::string, double>>>& runs) {
  std::vector<std::pair<std::string, double>> out;
  if (runs.empty()) return out;
  for (const auto& stage : runs.front()) {
    std::vector<double> values;
    for (const auto& run : runs) {
      for (const auto& s : run) {
        if (s.first == stage.first) values.push_back(s.second);
      }
    }
    out.emplace_back(stage.first, Summarize(values).median);
  }
  return out;
}

json PlaneOptionsJson(const PlaneExtractionOptions& o) {
  return {{"normals", NormalSettings(o.normals)},
          {"grid", {o.grid.rows, o.grid.cols}},
          {"kappa", o.kappa},
          {"mode_angle_deg", o.mode_angle_deg},
          {"mode_merge_angle_deg", o.mode_merge_angle_deg},
          {"reassign_angle_deg", o.reassign_angle_deg},
          {"reassign_radius", o.reassign_radius},
          {"reassign_passes", o.reassign_passes},
          {"merge_angle_deg", o.merge_angle_deg},
          {"merge_tolerance_fraction", o.merge_tolerance_fraction},
          {"edge_angle_deg", o.edge_angle_deg},
          {"absorb_distance_m", o.absorb_distance_m},
          {"absorb_max_fraction", o.absorb_max_fraction},
          {"min_plane_pixels", o.min_plane_pixels},
          {"min_plane_area_m2", o.min_plane_area_m2},
          {"tolerance", {{"a", o.tolerance.a}, {"b", o.tolerance.b}, {"c", o.tolerance.c},
                         {"k_sigma", o.tolerance.k_sigma}, {"min_m", o.tolerance.min_m}}}};
}

#ifdef VKSLAM_BENCH_HAVE_PEERS
PeerFrame ToPeerFrame(const DepthFrame& frame) {
  PeerFrame peer_frame;
  peer_frame.width = frame.depth.width;
  peer_frame.height = frame.depth.height;
  peer_frame.depth = frame.depth.data.data();
  peer_frame.depth_scale = frame.depth_scale;
  peer_frame.fx = frame.intrinsics.fx;
  peer_frame.fy = frame.intrinsics.fy;
  peer_frame.cx = frame.intrinsics.cx;
  peer_frame.cy = frame.intrinsics.cy;
  return peer_frame;
}

json PclPlaneSettingsJson(const PclPlaneOptions& o) {
  return {{"min_inliers", o.min_inliers},
          {"angular_threshold_deg", o.angular_threshold_deg},
          {"distance_threshold_m", o.distance_threshold_m},
          {"normals_max_depth_change_factor", o.max_depth_change_factor},
          {"normals_smoothing_size", o.normal_smoothing_size}};
}
#endif

}  // namespace

void Bench::MeasurePlanes() {
  if (!options_.planes) {
    Skip("planes", "--no-planes");
    return;
  }
  std::vector<PlaneFrame> frames;
  for (const DepthFrame& f : frames_) {
    if (f.depth.width == 640 && f.depth.height == 480) {
      PlaneFrame real;
      real.name = "tum";
      real.frame = f;
      real.description = f.source;
      frames.push_back(std::move(real));
    }
  }
  try {
    frames.push_back(MakeSyntheticRoomFrame());
  } catch (const std::exception& e) {
    Skip("planes synthetic frame", e.what());
  }
  json frame_info = json::array();
  for (const PlaneFrame& f : frames) {
    size_t valid = 0;
    for (uint16_t d : f.frame.depth.data) valid += d != 0;
    json j = {{"name", f.name},
              {"width", f.frame.depth.width},
              {"height", f.frame.depth.height},
              {"valid_pixels", valid},
              {"source", f.description}};
    if (!f.truth.empty()) {
      j["truth_planes_with_depth"] = CountLabelsAtLeast(f.truth, 1);
      j["truth_planes_min_pixels"] = CountLabelsAtLeast(f.truth, kPlaneQualityMinPixels);
    }
    frame_info.push_back(j);
  }
  meta_["plane_frames"] = frame_info;

  std::printf("\n== Plane extraction at 640x480 (%d warm-up calls, %d timed; quality counts "
              "planes with >= %d pixels)\n",
              kWarmupCalls, options_.runs, kPlaneQualityMinPixels);
  if (options_.run_cpu) MeasureVkslamPlanes({"vkslam-cpu", Backend::kCpu, options_.cpu_threads}, frames);
  if (options_.run_vulkan) MeasureVkslamPlanes({"vkslam-vulkan", Backend::kVulkan, 0}, frames);
  MeasurePeerPlanes(frames);
  ReportPlanes(frames);
}

void Bench::MeasureVkslamPlanes(const ImplSpec& spec, const std::vector<PlaneFrame>& frames) {
  const std::unique_ptr<Context> context = SectionContext(spec, "planes");
  if (!context) return;
  const bool is_vulkan = spec.backend == Backend::kVulkan;
  const int threads = is_vulkan ? LavapipeThreads(context->device_name()) : context->cpu_threads();
  for (const PlaneFrame& pf : frames) {
    const DepthFrame& frame = pf.frame;
    PlaneExtractionOptions options;
    options.normals.depth_scale = frame.depth_scale;
    // The whole pipeline from the depth image, normals included, through a PlaneExtractor kept
    // across calls (the per-frame API). Segmentation alone is its total minus the normals
    // stages (ReportPlanes); the NormalMap overload runs everything at full resolution and is
    // not what a user times.
    {
      Record record;
      record.kernel = "planes-" + pf.name;
      record.impl = spec.impl;
      record.device = context->device_name();
      record.threads = threads;
      record.width = frame.depth.width;
      record.height = frame.depth.height;
      record.warmup = kWarmupCalls;
      std::vector<std::vector<std::pair<std::string, double>>> stages;
      PlaneSegmentation last;
      try {
        PlaneExtractor extractor(*context, frame.intrinsics, options);
        for (int i = 0; i < kWarmupCalls + options_.runs; ++i) {
          const auto start = std::chrono::steady_clock::now();
          extractor.Extract(frame.depth, &last);
          const auto stop = std::chrono::steady_clock::now();
          if (i < kWarmupCalls) continue;
          record.wall_ms.push_back(std::chrono::duration<double, std::milli>(stop - start).count());
          stages.push_back(last.stage_ms);
        }
      } catch (const Error& e) {
        const std::string category = CategoryName(e.category());
        Skip(spec.impl + " " + record.kernel,
             (e.category() == Error::Category::kUnsupported ? "not yet on this backend (" +
                                                                  category + "): "
                                                            : category + ": ") +
                 e.what());
        continue;
      } catch (const std::exception& e) {
        Skip(spec.impl + " " + record.kernel, e.what());
        continue;
      }
      const Summary wall = Summarize(record.wall_ms);
      json stage_json = json::array();
      std::string stage_text;
      for (const auto& stage : StageMedians(stages)) {
        stage_json.push_back({{"stage", stage.first}, {"median_ms", stage.second}});
        stage_text += Format(" %s %.2f", stage.first.c_str(), stage.second);
      }
      record.settings = PlaneOptionsJson(options);
      record.settings["input"] = "DepthImageU16 (PlaneExtractor::Extract)";
      record.settings["frame"] = pf.name;
      record.settings["hz"] = wall.median > 0 ? 1000.0 / wall.median : 0.0;
      record.settings["stage_median_ms"] = stage_json;
      record.settings["planes"] = last.planes.size();
      record.settings["planes_min_pixels"] =
          CountLabelsAtLeast(last.labels.data, kPlaneQualityMinPixels);
      record.settings["normal_modes"] = last.normal_modes.size();
      std::printf("  %-14s %-16s median %8.3f ms (%6.1f Hz), %zu planes, stages:%s\n",
                  spec.impl.c_str(), record.kernel.c_str(), wall.median,
                  wall.median > 0 ? 1000.0 / wall.median : 0.0, last.planes.size(),
                  stage_text.c_str());
      plane_outputs_[spec.impl + "/" + record.kernel] = {
          last.labels.data, CountLabelsAtLeast(last.labels.data, kPlaneQualityMinPixels)};
      records_.push_back(std::move(record));
    }
  }
}

void Bench::MeasurePeerPlanes(const std::vector<PlaneFrame>& frames) {
#ifdef VKSLAM_BENCH_HAVE_PEERS
  if (!options_.peers) {
    Skip("plane peers", "--no-peers");
    return;
  }
  const PclPlaneOptions pcl_options;
  // Open3D's RANSAC takes about a second per call here: in --quick one untimed-warm-up-free call.
  const int open3d_warmup = options_.quick ? 0 : 1;
  const int open3d_runs = options_.quick ? 1 : options_.open3d_runs;
  for (const PlaneFrame& pf : frames) {
    const PeerFrame peer_frame = ToPeerFrame(pf.frame);
    struct Job {
      std::string impl;
      std::string kernel;
    };
    const std::vector<Job> jobs = {{"pcl-omps", "planes-" + pf.name},
                                   {"pcl-omps", "planes-seg-" + pf.name},
                                   {"open3d-ransac", "planes-" + pf.name}};
    for (const Job& job : jobs) {
      PeerPlaneResult result;
      try {
        if (job.impl == "pcl-omps") {
          const bool with_normals = job.kernel.rfind("planes-seg-", 0) != 0;
          result = RunPclOrganizedPlanes(peer_frame, pcl_options, with_normals, kWarmupCalls,
                                         options_.runs);
        } else {
          result = RunOpen3dSegmentPlane(peer_frame, kOpen3dPlaneDistance, kOpen3dRansacN,
                                         kOpen3dRansacIterations, kOpen3dSeed, open3d_warmup,
                                         open3d_runs);
        }
      } catch (const std::exception& e) {
        Skip(job.impl + " " + job.kernel, e.what());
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
      record.settings["version"] = result.version;
      for (const auto& kv : result.settings) record.settings[kv.first] = kv.second;
      if (job.impl == "pcl-omps") record.settings["options"] = PclPlaneSettingsJson(pcl_options);
      const Summary wall = Summarize(record.wall_ms);
      record.settings["frame"] = pf.name;
      record.settings["hz"] = wall.median > 0 ? 1000.0 / wall.median : 0.0;
      record.settings["input_points"] = result.input_points;
      record.settings["planes"] = result.planes.size();
      record.settings["planes_min_pixels"] =
          CountLabelsAtLeast(result.labels, kPlaneQualityMinPixels);
      json planes = json::array();
      for (const PeerPlane& p : result.planes) {
        planes.push_back({{"coefficients", {p.a, p.b, p.c, p.d}},
                          {"inliers", p.inliers},
                          {"peer_inliers", p.peer_inliers}});
      }
      record.settings["plane_list"] = planes;
      if (job.impl == "open3d-ransac") {
        record.note = Format("finds one plane by design; %d timed run(s)", open3d_runs);
      }
      std::printf("  %-14s %-16s median %8.3f ms (%6.1f Hz), %zu planes\n", job.impl.c_str(),
                  job.kernel.c_str(), wall.median, wall.median > 0 ? 1000.0 / wall.median : 0.0,
                  result.planes.size());
      plane_outputs_[job.impl + "/" + job.kernel] = {
          result.labels, CountLabelsAtLeast(result.labels, kPlaneQualityMinPixels)};
      records_.push_back(std::move(record));
    }
  }
#else
  (void)frames;
  Skip("plane peers", "built with VKSLAM_BENCH_PEERS=OFF");
#endif
}

void Bench::ReportPlanes(const std::vector<PlaneFrame>& frames) {
  std::printf("\n== Plane extraction quality and ratios at 640x480 (planes = labels with >= %d "
              "pixels; IoU: for each reference plane with >= %d pixels, the best IoU of any "
              "plane of the row; ratio = ours median / peer median, < 1: vkslam faster)\n",
              kPlaneQualityMinPixels, kPlaneQualityMinPixels);
  std::printf("%-6s %-14s %-16s %10s %8s %7s %-12s %6s %8s %8s\n", "frame", "impl", "kernel",
              "median_ms", "Hz", "planes", "reference", "refs", "mean_iou", "min_iou");
  const std::vector<std::string> impls = {"vkslam-cpu", "vkslam-vulkan", "pcl-omps",
                                          "open3d-ransac"};
  for (const PlaneFrame& pf : frames) {
    const std::string full = "planes-" + pf.name;
    const std::string seg = "planes-seg-" + pf.name;
    const auto pcl = plane_outputs_.find("pcl-omps/" + full);
    for (const std::string& kernel : {full, seg}) {
      for (const std::string& impl : impls) {
        const Record* record = Find(kernel, impl, pf.frame.depth.width);
        const auto output = plane_outputs_.find(impl + "/" + kernel);
        if (record == nullptr || output == plane_outputs_.end()) continue;
        json entry = {{"frame", pf.name},
                      {"impl", impl},
                      {"kernel", kernel},
                      {"median_ms", Summarize(record->wall_ms).median},
                      {"planes_min_pixels", output->second.planes}};
        std::string reference = "-";
        OverlapStats overlap;
        if (!pf.truth.empty()) {
          reference = "ground truth";
          overlap = BestOverlap(pf.truth, output->second.labels, kPlaneQualityMinPixels);
          entry["iou"] = OverlapJson(overlap, "ground-truth plane ids (pixels with depth)");
        } else if (pcl != plane_outputs_.end() && impl.rfind("vkslam", 0) == 0) {
          reference = "pcl-omps";
          overlap = BestOverlap(pcl->second.labels, output->second.labels,
                                kPlaneQualityMinPixels);
          entry["iou"] = OverlapJson(overlap, "pcl-omps planes (with its normals)");
        }
        const double median = Summarize(record->wall_ms).median;
        std::printf("%-6s %-14s %-16s %10.3f %8.1f %7d %-12s %6s %8s %8s\n", pf.name.c_str(),
                    impl.c_str(), kernel.c_str(), median, median > 0 ? 1000.0 / median : 0.0,
                    output->second.planes, reference.c_str(),
                    reference == "-" ? "-" : Format("%d", overlap.reference_planes).c_str(),
                    std::isnan(overlap.mean_iou) ? "-" : Format("%.3f", overlap.mean_iou).c_str(),
                    std::isnan(overlap.min_iou) ? "-" : Format("%.3f", overlap.min_iou).c_str());
        plane_quality_.push_back(entry);
      }
    }
    // Time ratios: the whole pipeline against PCL with its normals and against Open3D; from a
    // normal map against PCL's segmentation alone.
    struct Pair {
      std::string ours_kernel, peer_impl, peer_kernel;
    };
    const std::vector<Pair> pairs = {{full, "pcl-omps", full},
                                     {seg, "pcl-omps", seg},
                                     {full, "open3d-ransac", full}};
    for (const Pair& pair : pairs) {
      const Record* peer = Find(pair.peer_kernel, pair.peer_impl, pf.frame.depth.width);
      if (peer == nullptr) continue;
      for (const std::string ours_impl : {"vkslam-cpu", "vkslam-vulkan"}) {
        const Record* ours = Find(pair.ours_kernel, ours_impl, pf.frame.depth.width);
        if (ours == nullptr) continue;
        const double ours_ms = Summarize(ours->wall_ms).median;
        const double peer_ms = Summarize(peer->wall_ms).median;
        std::printf("ratio %-6s %-14s %-16s / %-14s %-16s = %8.3f  (%.3f / %.3f ms)\n",
                    pf.name.c_str(), ours_impl.c_str(), pair.ours_kernel.c_str(),
                    pair.peer_impl.c_str(), pair.peer_kernel.c_str(), ours_ms / peer_ms, ours_ms,
                    peer_ms);
        ratios_.push_back({{"width", pf.frame.depth.width},
                           {"height", pf.frame.depth.height},
                           {"frame", pf.name},
                           {"ours_impl", ours_impl},
                           {"ours_kernel", pair.ours_kernel},
                           {"ours_threads", ours->threads},
                           {"ours_median_ms", ours_ms},
                           {"peer_impl", pair.peer_impl},
                           {"peer_kernel", pair.peer_kernel},
                           {"peer_threads", peer->threads},
                           {"peer_median_ms", peer_ms},
                           {"ratio_ours_over_peer", ours_ms / peer_ms}});
      }
      // Segmentation alone, ours read off the whole pipeline: its median minus the medians of
      // its normal stages ("cluster normals": the pyramid and the clustering level's normals;
      // "normals" at full resolution where the pipeline times them apart, which it does only
      // at clustering level 0: otherwise they are computed inside "refine"), as PCL's
      // segmentation alone excludes its normals.
      if (pair.peer_kernel != seg) continue;
      for (const std::string ours_impl : {"vkslam-cpu", "vkslam-vulkan"}) {
        const Record* ours = Find(full, ours_impl, pf.frame.depth.width);
        if (ours == nullptr || !ours->settings.contains("stage_median_ms")) continue;
        double normals_ms = 0.0;
        bool any = false;
        for (const json& stage : ours->settings["stage_median_ms"]) {
          if (stage["stage"] == "normals" || stage["stage"] == "cluster normals") {
            normals_ms += stage["median_ms"].get<double>();
            any = true;
          }
        }
        if (!any) continue;
        const double ours_ms = Summarize(ours->wall_ms).median - normals_ms;
        const double peer_ms = Summarize(peer->wall_ms).median;
        std::printf("ratio %-6s %-14s %-16s / %-14s %-16s = %8.3f  (%.3f / %.3f ms; ours = "
                    "whole call minus its normal stages)\n",
                    pf.name.c_str(), ours_impl.c_str(), (full + "-nonormals").c_str(),
                    pair.peer_impl.c_str(), pair.peer_kernel.c_str(), ours_ms / peer_ms, ours_ms,
                    peer_ms);
        ratios_.push_back({{"width", pf.frame.depth.width},
                           {"height", pf.frame.depth.height},
                           {"frame", pf.name},
                           {"ours_impl", ours_impl},
                           {"ours_kernel", full + " minus its normal stages' medians"},
                           {"ours_threads", ours->threads},
                           {"ours_median_ms", ours_ms},
                           {"peer_impl", pair.peer_impl},
                           {"peer_kernel", pair.peer_kernel},
                           {"peer_threads", peer->threads},
                           {"peer_median_ms", peer_ms},
                           {"ratio_ours_over_peer", ours_ms / peer_ms}});
      }
    }
  }
}

// Fixtures for tests: PCL OrganizedMultiPlaneSegmentation on every bundled depth frame and on
// the shared frames of tests/support/shared_plane_frames.h (when ../shared/data is here), with
// the PCL settings of the bench rows. Deterministic (PCL's classes here are single-threaded and
// draw no random numbers); paths in the JSON are relative to the repository.
#ifdef VKSLAM_BENCH_HAVE_PEERS
namespace {
// PCL on one frame -> <dir>/<stem>_labels.png and <dir>/<stem>.json; `source` names the frame.
void DumpPclPlanesOf(const DepthFrame& frame, const std::string& source, const std::string& stem,
                     const std::string& dir) {
  namespace fs = std::filesystem;
  const PclPlaneOptions options;
  const PeerPlaneResult result =
      RunPclOrganizedPlanes(ToPeerFrame(frame), options, /*include_normals=*/false, 0, 1);
  const fs::path labels_path = fs::path(dir) / (stem + "_labels.png");
  const fs::path json_path = fs::path(dir) / (stem + ".json");
  DepthImageU16 labels(frame.depth.width, frame.depth.height);
  labels.data = result.labels;
  WriteDepthPng(labels_path.string(), labels);
  nlohmann::ordered_json regions = nlohmann::ordered_json::array();
  for (size_t k = 0; k < result.planes.size(); ++k) {
    const PeerPlane& p = result.planes[k];
    regions.push_back({{"label", k + 1},
                       {"inliers", p.inliers},
                       {"pcl_inlier_indices", p.peer_inliers},
                       {"coefficients", {p.a, p.b, p.c, p.d}}});
  }
  nlohmann::ordered_json settings = nlohmann::ordered_json::object();
  for (const auto& kv : result.settings) {
    if (kv.first != "timed") settings[kv.first] = kv.second;
  }
  const nlohmann::ordered_json out = {
      {"what", "PCL OrganizedMultiPlaneSegmentation output, as a test fixture"},
      {"generator", "vkslam-bench --dump-pcl-planes (bench/planes_bench.cpp DumpPclPlanes)"},
      {"peer", result.version},
      {"source", source},
      {"width", frame.depth.width},
      {"height", frame.depth.height},
      {"depth_scale", frame.depth_scale},
      {"intrinsics",
       {frame.intrinsics.fx, frame.intrinsics.fy, frame.intrinsics.cx, frame.intrinsics.cy}},
      {"cloud",
       "organized, x = (u - cx) z / fx, y = (v - cy) z / fy, z = d / depth_scale, "
       "NaN where d = 0"},
      {"settings", settings},
      {"labels_png", labels_path.filename().string()},
      {"labels",
       "16-bit PNG, 0 = no region, k = regions[k - 1] in segmentAndRefine's order; "
       "inliers = pixels with that label; pcl_inlier_indices = the size of PCL's "
       "inlier list (refine can list a pixel twice)"},
      {"coefficients", "a x + b y + c z + d = 0, camera frame, metres, as PCL returns them"},
      {"regions", regions}};
  WriteFileAtomically(json_path.string(), [&](std::ostream& file) { file << out.dump(2) << "\n"; });
  std::printf("%s: %zu regions -> %s, %s\n", source.c_str(), result.planes.size(),
              labels_path.string().c_str(), json_path.string().c_str());
}
}  // namespace
#endif

int DumpPclPlanes(const std::string& dir) {
#ifdef VKSLAM_BENCH_HAVE_PEERS
  namespace fs = std::filesystem;
  const fs::path data = VKSLAM_BENCH_TEST_DATA;
  std::vector<fs::path> depth_files;
  for (const fs::directory_entry& sequence : fs::directory_iterator(data)) {
    const fs::path depth_dir = sequence.path() / "depth";
    if (!sequence.is_directory() || !fs::is_directory(depth_dir)) continue;
    for (const fs::directory_entry& file : fs::directory_iterator(depth_dir)) {
      if (file.path().extension() == ".png") depth_files.push_back(file.path());
    }
  }
  std::sort(depth_files.begin(), depth_files.end());
  if (depth_files.empty()) {
    throw std::runtime_error("--dump-pcl-planes: no depth PNGs under " + data.string() +
                             "/*/depth/");
  }
  fs::create_directories(dir);
  for (const fs::path& path : depth_files) {
    DepthFrame frame;
    frame.depth = ReadDepthPng(path.string());
    frame.intrinsics = TumFreiburg1Intrinsics();
    frame.depth_scale = 5000.f;
    const std::string sequence = path.parent_path().parent_path().filename().string();
    DumpPclPlanesOf(frame, "tests/data/" + sequence + "/depth/" + path.filename().string(),
                    sequence + "_" + path.stem().string() + "_pcl_omps", dir);
  }
  // The shared frames, read as the test reads them; as 16-bit depth for PCL at each frame's
  // depth_scale (exact for TUM and the grabber clouds).
  const fs::path shared = fs::path(VKSLAM_BENCH_ODOMETRY_FOLDER).parent_path();
  for (const testing::SharedPlaneFrame& shared_frame :
       testing::SharedPlaneFrames(shared.string())) {
    const std::string source = "../shared/data/" + shared_frame.sequence + "/" + shared_frame.file;
    const testing::LoadedDepthFrame loaded =
        testing::LoadSharedPlaneFrame(shared.string(), shared_frame);
    DepthFrame frame;
    frame.depth = DepthImageU16(loaded.depth_m.width, loaded.depth_m.height, 0);
    for (size_t i = 0; i < loaded.depth_m.data.size(); ++i) {
      const float d = std::round(loaded.depth_m.data[i] * shared_frame.depth_scale);
      frame.depth.data[i] = uint16_t(std::min(d, 65535.f));
    }
    frame.intrinsics = loaded.intrinsics;
    frame.depth_scale = shared_frame.depth_scale;
    DumpPclPlanesOf(frame, source, shared_frame.FixtureStem(), dir);
  }
  return 0;
#else
  (void)dir;
  throw std::runtime_error("--dump-pcl-planes needs a build with -DVKSLAM_BENCH_PEERS=ON (PCL)");
#endif
}
}  // namespace bench
}  // namespace vkslam
