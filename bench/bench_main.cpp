// vkslam-bench: machine limits, engine overhead, vkslam kernels on every backend and, when built
// with VKSLAM_BENCH_PEERS=ON, PCL and Open3D on the same frames, all in one run. See README.md.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <unordered_map>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench_common.h"
#include "registration_bench.h"
#include "machine_limits.h"
#include "vkslam/engine/context.h"
#include "vkslam/engine/probe/diagnostics.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/planes/plane_extraction.h"
#include "vkslam/host/odometry/rgbd_odometry.h"
#include "vkslam/host/synthetic/synthetic_scene.h"
#include "vkslam/host/io/trajectory.h"
#include "vkslam/host/evaluation/trajectory_evaluation.h"
#include "vkslam/host/io/tum_dataset.h"
#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/core/image.h"
#include "vkslam/kernels/image/normals.h"
#include "vkslam/kernels/image/pyramid.h"

#ifdef VKSLAM_BENCH_HAVE_PEERS
#include "peers/peers.h"
#include "peers/peers_odometry.h"
#endif

#ifndef VKSLAM_BENCH_DEFAULT_DEPTH
#define VKSLAM_BENCH_DEFAULT_DEPTH "tests/data/tum_fr1_xyz/depth/1305031102.262886.png"
#endif
#ifndef VKSLAM_BENCH_TEST_DATA
#define VKSLAM_BENCH_TEST_DATA "tests/data"
#endif
#ifndef VKSLAM_BENCH_ODOMETRY_FOLDER
#define VKSLAM_BENCH_ODOMETRY_FOLDER "../shared/data/tum_fr1_rpy_seg_a"
#endif

namespace vkslam {
namespace bench {
namespace {

using nlohmann::json;

constexpr int kWarmupCalls = 3;
constexpr int kBandwidthRuns = 20;
constexpr int kFirstTouchRuns = 10;
constexpr int kRoundTripRuns = 200;
// PCL's tutorial values for IntegralImageNormalEstimation.
constexpr float kPclMaxDepthChangeFactor = 0.02f;
constexpr float kPclNormalSmoothingSize = 10.0f;
constexpr int kOpen3dKnn = 30;
// Plane extraction. Quality counts planes with at least this many pixels (and ground-truth
// planes with at least this many pixels with depth); smaller ones are not compared.
constexpr int kPlaneQualityMinPixels = 5000;
// Open3D SegmentPlane (its defaults except iterations: 1000 instead of 100) and its seed.
constexpr double kOpen3dPlaneDistance = 0.01;
constexpr int kOpen3dRansacN = 3;
constexpr int kOpen3dRansacIterations = 1000;
constexpr unsigned kOpen3dSeed = 42;
// RGB-D odometry. Vulkan warms up on its first frames only (they build and JIT-compile every
// pipeline; lavapipe then takes about a second per frame, hence its shorter default run).
constexpr int kOdometryVulkanWarmupFrames = 3;
constexpr int kOdometryVulkanDefaultFrames = 20;
constexpr int kOdometryDefaultFrames = 80;
constexpr double kOdometryRpeDeltaS = 1.0;
constexpr float kTumDepthScale = 5000.f;

struct Options {
  bool quick = false;
  int runs = 30;
  int open3d_runs = 5;
  int cpu_threads = 0;  // 0: the CPU backend's default
  std::string json_path;
  std::string depth_path = VKSLAM_BENCH_DEFAULT_DEPTH;
  bool run_cpu = true;
  bool run_vulkan = true;
  bool peers = true;
  bool planes = true;
  bool odometry = true;
  bool registration = true;
  // The structure ICP's nearest search walks on the Vulkan backend (ContextOptions).
  DeviceNearestStructure device_nearest = DeviceNearestStructure::kAuto;
  std::string odometry_folder = VKSLAM_BENCH_ODOMETRY_FOLDER;
  int odometry_frames = kOdometryDefaultFrames;
  int odometry_vulkan_frames = 0;  // 0: min(odometry_frames, kOdometryVulkanDefaultFrames)
  std::string dump_pcl_planes_dir;  // non-empty: write PCL plane fixtures there and exit
};

void PrintUsage() {
  std::printf(
      "usage: vkslam-bench [options]\n"
      "  --quick            VGA only, 5 timed runs (demo)\n"
      "  --runs N           timed runs per vkslam / PCL measurement (default 30)\n"
      "  --open3d-runs N    timed runs for Open3D EstimateNormals (default 5; it is slow)\n"
      "  --threads N        OpenMP threads of the vkslam-cpu backend (default: its default)\n"
      "  --backends LIST    comma-separated subset of cpu,vulkan (default cpu,vulkan)\n"
      "  --depth PATH       16-bit TUM depth PNG (default %s)\n"
      "  --json FILE        also write every measurement as JSON\n"
      "  --no-peers         skip PCL / Open3D even when built in\n"
      "  --no-planes        skip the plane-extraction rows\n"
      "  --no-odometry      skip the RGB-D odometry rows\n"
      "  --no-registration  skip the nearest-neighbour and ICP registration rows\n"
      "  --device-nearest auto|grid|tree\n"
      "                     what the vulkan registrations' nearest search walks (default auto:\n"
      "                     the tree on a CPU device, the grid on a GPU)\n"
      "  --odometry-folder PATH\n"
      "                     TUM RGB-D folder with groundtruth.txt (default %s)\n"
      "  --odometry-frames N\n"
      "                     frames of the folder the CPU and Open3D rows track (default %d)\n"
      "  --odometry-vulkan-frames N\n"
      "                     frames the vulkan rows track (default min(N, %d))\n"
      "  --dump-pcl-planes DIR\n"
      "                     only write PCL OrganizedMultiPlaneSegmentation labels (16-bit PNG)\n"
      "                     and regions (JSON) for each %s/*/depth/*.png into DIR\n",
      VKSLAM_BENCH_DEFAULT_DEPTH, VKSLAM_BENCH_ODOMETRY_FOLDER, kOdometryDefaultFrames,
      kOdometryVulkanDefaultFrames, VKSLAM_BENCH_TEST_DATA);
}

int ParsePositive(const std::string& flag, const char* text) {
  char* end = nullptr;
  const long value = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || value < 1 || value > 100000) {
    throw std::runtime_error(flag + " expects an integer in [1, 100000], got '" + text + "'");
  }
  return static_cast<int>(value);
}

Options ParseArgs(int argc, char** argv) {
  Options options;
  bool runs_given = false;
  bool open3d_runs_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) throw std::runtime_error(arg + " needs a value");
      return argv[++i];
    };
    if (arg == "--quick") {
      options.quick = true;
    } else if (arg == "--runs") {
      options.runs = ParsePositive(arg, value());
      runs_given = true;
    } else if (arg == "--open3d-runs") {
      options.open3d_runs = ParsePositive(arg, value());
      open3d_runs_given = true;
    } else if (arg == "--threads") {
      options.cpu_threads = ParsePositive(arg, value());
    } else if (arg == "--json") {
      options.json_path = value();
    } else if (arg == "--depth") {
      options.depth_path = value();
    } else if (arg == "--backends") {
      options.run_cpu = options.run_vulkan = false;
      std::stringstream list(value());
      std::string item;
      while (std::getline(list, item, ',')) {
        if (item == "cpu") {
          options.run_cpu = true;
        } else if (item == "vulkan") {
          options.run_vulkan = true;
        } else {
          throw std::runtime_error("--backends: unknown backend '" + item +
                                   "' (expected a comma-separated subset of cpu,vulkan)");
        }
      }
    } else if (arg == "--no-peers") {
      options.peers = false;
    } else if (arg == "--no-planes") {
      options.planes = false;
    } else if (arg == "--no-odometry") {
      options.odometry = false;
    } else if (arg == "--no-registration") {
      options.registration = false;
    } else if (arg == "--device-nearest") {
      const std::string v = value();
      if (v == "auto") {
        options.device_nearest = DeviceNearestStructure::kAuto;
      } else if (v == "grid") {
        options.device_nearest = DeviceNearestStructure::kGrid;
      } else if (v == "tree") {
        options.device_nearest = DeviceNearestStructure::kTree;
      } else {
        throw std::runtime_error("--device-nearest: '" + v + "' (expected auto, grid or tree)");
      }
    } else if (arg == "--odometry-folder") {
      options.odometry_folder = value();
    } else if (arg == "--odometry-frames" || arg == "--odometry-vulkan-frames") {
      const int frames = ParsePositive(arg, value());
      // One frame only builds the first keyframe: nothing would be solved or timed.
      if (frames < 2) throw std::runtime_error(arg + " needs at least 2 frames");
      (arg == "--odometry-frames" ? options.odometry_frames : options.odometry_vulkan_frames) =
          frames;
    } else if (arg == "--dump-pcl-planes") {
      options.dump_pcl_planes_dir = value();
    } else if (arg == "--help" || arg == "-h") {
      PrintUsage();
      std::exit(0);
    } else {
      throw std::runtime_error("unknown argument '" + arg + "' (see --help)");
    }
  }
  if (options.quick) {
    if (!runs_given) options.runs = 5;
    if (!open3d_runs_given) options.open3d_runs = 3;
  }
  return options;
}

std::string CpuModel() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpuinfo, line)) {
    if (line.rfind("model name", 0) == 0) {
      const size_t colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(' ', colon + 1));
    }
  }
  return "unknown CPU";
}

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  char text[32];
  std::strftime(text, sizeof(text), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  return text;
}

// Worker threads lavapipe uses (LP_NUM_THREADS, else one per hardware thread); 0 for devices
// that are not CPU implementations.
int LavapipeThreads(const std::string& device_name) {
  if (device_name.find("llvmpipe") == std::string::npos) return 0;
  if (const char* env = std::getenv("LP_NUM_THREADS")) return std::atoi(env);
  return static_cast<int>(std::thread::hardware_concurrency());
}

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

struct BandwidthLimits {
  std::map<int, double> memcpy_gb_per_s;
  std::map<int, double> triad_gb_per_s;

  double Limit(int threads) const {
    if (memcpy_gb_per_s.empty()) return 0;
    // Exact thread count if measured, else the largest measured count below it, else the
    // smallest measured.
    auto it = memcpy_gb_per_s.upper_bound(threads);
    const int key = it == memcpy_gb_per_s.begin() ? it->first : std::prev(it)->first;
    return std::max(memcpy_gb_per_s.at(key), triad_gb_per_s.at(key));
  }
};

struct ImplSpec {
  std::string impl;
  Backend backend;
  int cpu_threads;
};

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

// --- Plane extraction ----------------------------------------------------------------------

// A frame for the plane rows: depth, and for synthetic frames the ground-truth plane ids.
struct PlaneFrame {
  std::string name;  // "tum" or "synth": the suffix of the record's kernel name
  DepthFrame frame;
  // Ground-truth plane id per pixel where the depth is valid (0 elsewhere); empty for real
  // frames.
  std::vector<uint16_t> truth;
  std::string description;
};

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

// One label image and how it scored, kept for the comparisons after the timing.
struct PlaneOutput {
  std::vector<uint16_t> labels;
  int planes = 0;
};

// --- RGB-D odometry ------------------------------------------------------------------------

// The TUM folder of the odometry rows, decoded once before anything is timed.
struct OdometryData {
  std::string folder;
  size_t folder_frames = 0;      // associated frames in the folder
  std::vector<TumFrame> frames;  // the first --odometry-frames of them
  std::vector<RgbImage> rgb;
  std::vector<DepthImageU16> depth;
  double decode_ms = 0.0;  // all PNGs, untimed by the rows
  Trajectory ground_truth;
  std::string ground_truth_error;  // non-empty: why the rows are not scored
};

// One timed pass over the first `frames` frames of the folder.
struct OdometryRow {
  std::string impl;  // vkslam-cpu, vkslam-cpu-1t, vkslam-vulkan, open3d
  std::string mode;  // photometric, hybrid; Open3D: color, hybrid (its term names)
  std::string device;
  int threads = 0;
  int frames = 0;
  int warmup_frames = 0;
  // Per frame 1 .. frames-1 (frame 0 only becomes the first keyframe, or Open3D's first
  // RGBDImage): the stages and their sum. Open3D has one wall time per pair and no stages.
  std::vector<double> frame_ms, solve_ms, total_ms;
  std::vector<double> evaluations;
  int refused = 0;     // vkslam: updates refused by the solver; Open3D: pairs it reports failed
  int keyframes = -1;  // vkslam: frames that became the keyframe, frame 0 included; -1: n/a
  Trajectory trajectory;
  json settings = json::object();
};

class Bench {
 public:
  explicit Bench(const Options& options) : options_(options) {}

  int Run();

 private:
  void PrintHeader();
  void LoadFrames();
  void MeasureMachineLimits();
  void MeasureVulkanStream();
  void MeasureVulkanLoadFloor();
  void MeasureEngine();
  void MeasureKernels(const ImplSpec& spec);
  void MeasurePeers();
  void MeasurePlanes();
  std::unique_ptr<Context> SectionContext(const ImplSpec& spec, const std::string& section);
  void MeasureVkslamPlanes(const ImplSpec& spec, const std::vector<PlaneFrame>& frames);
  void MeasurePeerPlanes(const std::vector<PlaneFrame>& frames);
  void ReportPlanes(const std::vector<PlaneFrame>& frames);
  void MeasureOdometry();
  void MeasureVkslamOdometry(const ImplSpec& spec, const std::vector<AlignmentTerms>& modes,
                             int frames, const OdometryData& data);
  void MeasurePeerOdometry(const OdometryData& data);
  void ReportOdometry(const OdometryData& data);
  void ReportRatios();
  void ReportAccuracy();
  void ReportVulkanFloor();
  void WriteJson() const;
  void Skip(const std::string& what, const std::string& reason);
  const Record* Find(const std::string& kernel, const std::string& impl, int width) const;

  Options options_;
  json meta_ = json::object();
  std::string cpu_model_;
  int default_threads_ = 1;
  std::vector<DepthFrame> frames_;
  BandwidthLimits limits_;
  std::vector<Record> records_;
  json engine_ = json::object();
  json skipped_ = json::array();
  json ratios_ = json::array();
  json accuracy_ = json::array();
  json plane_quality_ = json::array();
  json odometry_ = json::object();
  json registration_ = json::object();
  std::vector<OdometryRow> odometry_rows_;
  // Plane label images kept for the quality comparison, keyed by "impl/kernel".
  std::map<std::string, PlaneOutput> plane_outputs_;
  // VGA outputs kept for the accuracy comparison, keyed by "impl/kernel".
  std::map<std::string, NormalMap> vga_ours_;
#ifdef VKSLAM_BENCH_HAVE_PEERS
  std::map<std::string, PeerResult> vga_peers_;
#endif
};

void Bench::Skip(const std::string& what, const std::string& reason) {
  std::printf("SKIP %s: %s\n", what.c_str(), reason.c_str());
  skipped_.push_back({{"what", what}, {"reason", reason}});
}

const Record* Bench::Find(const std::string& kernel, const std::string& impl, int width) const {
  for (const Record& r : records_) {
    if (r.kernel == kernel && r.impl == impl && r.width == width) return &r;
  }
  return nullptr;
}

void Bench::PrintHeader() {
  cpu_model_ = CpuModel();
  meta_["tool"] = "vkslam-bench";
  meta_["date_utc"] = UtcNow();
  meta_["cpu_model"] = cpu_model_;
  meta_["hardware_threads"] = std::thread::hardware_concurrency();
  meta_["runs"] = options_.runs;
  meta_["open3d_runs"] = options_.open3d_runs;
  meta_["warmup"] = kWarmupCalls;
  meta_["quick"] = options_.quick;
  std::printf("vkslam-bench  %s\n", meta_["date_utc"].get<std::string>().c_str());
  std::printf("CPU: %s, %u hardware threads\n", cpu_model_.c_str(),
              std::thread::hardware_concurrency());

  std::string why;
  const std::vector<DeviceInfo> devices = ListVulkanDevices(&why);
  json device_list = json::array();
  if (devices.empty()) std::printf("Vulkan devices: none (%s)\n", why.c_str());
  for (const DeviceInfo& d : devices) {
    std::printf("Vulkan device %d: %s [%s, Vulkan %s, %s]%s%s\n", d.index, d.name.c_str(),
                d.type.c_str(), d.api_version.c_str(), d.driver.c_str(),
                d.usable ? "" : " unusable: ", d.unusable_reason.c_str());
    device_list.push_back({{"index", d.index},
                           {"name", d.name},
                           {"type", d.type},
                           {"api_version", d.api_version},
                           {"driver", d.driver},
                           {"usable", d.usable},
                           {"subgroup_size", d.subgroup_size}});
  }
  meta_["vulkan_devices"] = device_list;
  if (const char* lp = std::getenv("LP_NUM_THREADS")) meta_["LP_NUM_THREADS"] = lp;
}

void Bench::LoadFrames() {
  DepthFrame source;
  source.depth = ReadDepthPng(options_.depth_path);
  source.intrinsics = TumFreiburg1Intrinsics();
  source.depth_scale = 5000.f;
  source.source = options_.depth_path;
  if (source.depth.width != 640 || source.depth.height != 480) {
    std::printf("note: %s is %dx%d; TUM fr1 intrinsics are for 640x480 and are scaled as if the "
                "image were a resampled 640x480 frame\n",
                options_.depth_path.c_str(), source.depth.width, source.depth.height);
    const double sx = double(source.depth.width) / 640.0;
    const double sy = double(source.depth.height) / 480.0;
    const PinholeIntrinsics vga = TumFreiburg1Intrinsics();
    source.intrinsics.fx = float(vga.fx * sx);
    source.intrinsics.fy = float(vga.fy * sy);
    source.intrinsics.cx = float((vga.cx + 0.5) * sx - 0.5);
    source.intrinsics.cy = float((vga.cy + 0.5) * sy - 0.5);
  }
  std::vector<std::pair<int, int>> sizes = {{320, 240}, {640, 480}, {1280, 720}};
  if (options_.quick) sizes = {{640, 480}};
  json frames = json::array();
  for (const auto& size : sizes) {
    frames_.push_back(ResampleNearest(source, size.first, size.second));
    const DepthFrame& f = frames_.back();
    size_t valid = 0;
    for (uint16_t d : f.depth.data) valid += d != 0;
    frames.push_back({{"width", f.depth.width},
                      {"height", f.depth.height},
                      {"valid_pixels", valid},
                      {"fx", f.intrinsics.fx},
                      {"fy", f.intrinsics.fy},
                      {"cx", f.intrinsics.cx},
                      {"cy", f.intrinsics.cy},
                      {"depth_scale", f.depth_scale},
                      {"source", f.source}});
    std::printf("frame %dx%d: %zu valid pixels, fx %.2f fy %.2f cx %.2f cy %.2f (%s)\n",
                f.depth.width, f.depth.height, valid, f.intrinsics.fx, f.intrinsics.fy,
                f.intrinsics.cx, f.intrinsics.cy, f.source.c_str());
  }
  meta_["frames"] = frames;
}

void Bench::MeasureMachineLimits() {
  std::set<int> thread_counts = {default_threads_, 1};
  std::printf("\n== Machine limits (arrays of %zu MiB, median of %d, GB = 1e9 B)\n",
              kBandwidthArrayBytes >> 20, kBandwidthRuns);
  json limits = json::array();
  for (auto it = thread_counts.rbegin(); it != thread_counts.rend(); ++it) {
    const int threads = *it;
    Record copy = MeasureMemcpyBandwidth(threads, kBandwidthRuns);
    Record triad = MeasureTriadBandwidth(threads, kBandwidthRuns);
    copy.device = triad.device = "host memory (" + cpu_model_ + ")";
    limits_.memcpy_gb_per_s[threads] = copy.GbPerS();
    limits_.triad_gb_per_s[threads] = triad.GbPerS();
    const double limit = limits_.Limit(threads);
    copy.bandwidth_limit_gb_per_s = triad.bandwidth_limit_gb_per_s = limit;
    std::printf("threads %d: memcpy %.2f GB/s (min %.3f ms), triad %.2f GB/s (min %.3f ms) -> "
                "bandwidth limit %.2f GB/s\n",
                threads, copy.GbPerS(), Summarize(copy.wall_ms).min, triad.GbPerS(),
                Summarize(triad.wall_ms).min, limit);
    limits.push_back({{"threads", threads},
                      {"memcpy_gb_per_s", copy.GbPerS()},
                      {"triad_gb_per_s", triad.GbPerS()},
                      {"limit_gb_per_s", limit}});
    records_.push_back(copy);
    records_.push_back(triad);
    Record touch = MeasureFirstTouchBandwidth(threads, kFirstTouchRuns);
    touch.device = copy.device;
    touch.bandwidth_limit_gb_per_s = limit;
    std::printf("threads %d: first touch of fresh pages %.2f GB/s (not part of the limit; what "
                "writing newly allocated output costs)\n",
                threads, touch.GbPerS());
    limits.back()["first_touch_gb_per_s"] = touch.GbPerS();
    records_.push_back(touch);
  }
  meta_["bandwidth_limits"] = limits;
  MeasureVulkanStream();
  MeasureVulkanLoadFloor();
}

void Bench::MeasureVulkanStream() {
  if (!options_.run_vulkan) {
    Skip("vulkan-stream", "--backends excludes vulkan");
    return;
  }
  try {
    ContextOptions context_options;
    context_options.quiet = true;
    Context context(Backend::kVulkan, context_options);
    const int threads = LavapipeThreads(context.device_name());
    for (const DepthFrame& frame : frames_) {
      Record record = MeasureVulkanStreamBandwidth(context, threads, frame.depth.width,
                                                   frame.depth.height, kBandwidthRuns);
      if (threads > 0) record.bandwidth_limit_gb_per_s = limits_.Limit(threads);
      const Summary device = Summarize(record.device_ms);
      std::printf("vulkan-stream %dx%d on %s (workgroup %dx%d): device median %.3f ms = %.2f "
                  "GB/s (min %.3f ms), wall %.3f ms; the floor of any kernel writing two vec4 "
                  "per pixel there\n",
                  record.width, record.height, record.device.c_str(),
                  record.settings["workgroup"][0].get<int>(),
                  record.settings["workgroup"][1].get<int>(), device.median,
                  record.bytes_moved / (device.median * 1e-3) / 1e9, device.min,
                  Summarize(record.wall_ms).median);
      records_.push_back(std::move(record));
    }
  } catch (const std::exception& e) {
    Skip("vulkan-stream", e.what());
  }
}

// What one buffer read costs the device, by address pattern (engine/probe/diagnostics.h): a search
// reads one vec4 per point it tests, so this bounds its queries from below per point.
void Bench::MeasureVulkanLoadFloor() {
  if (!options_.run_vulkan) {
    Skip("vulkan-load", "--backends excludes vulkan");
    return;
  }
  try {
    ContextOptions context_options;
    context_options.quiet = true;
    Context context(Backend::kVulkan, context_options);
    nlohmann::json floor = nlohmann::json::object();
    std::string line;
    int invocations = 0, loads = 0;
    for (LoadPattern pattern :
         {LoadPattern::kUniform, LoadPattern::kContiguous, LoadPattern::kScattered}) {
      const LoadFloorStats stats = MeasureLoadFloor(context, pattern, kBandwidthRuns);
      invocations = stats.invocations;
      loads = stats.loads;
      floor[LoadPatternName(pattern)] = {{"ns_per_load", stats.NsPerLoad()},
                                         {"device_ms", stats.device_ms}};
      char part[64];
      std::snprintf(part, sizeof(part), "%s%s %.3f", line.empty() ? "" : " / ",
                    LoadPatternName(pattern), stats.NsPerLoad());
      line += part;
    }
    floor["invocations"] = invocations;
    floor["loads_per_invocation"] = loads;
    meta_["vulkan_load_floor"] = floor;
    std::printf("vulkan-load on %s: one vec4 read per invocation costs %s ns (device medians, "
                "%d invocations x %d reads of a 1 MiB buffer); the least a search can spend per "
                "point it tests there\n",
                context.device_name().c_str(), line.c_str(), invocations, loads);
  } catch (const std::exception& e) {
    Skip("vulkan-load", e.what());
  }
}

void Bench::MeasureEngine() {
  std::printf("\n== Engine\n");
  if (!options_.run_vulkan) {
    Skip("empty-dispatch round trip", "--backends excludes vulkan");
    return;
  }
  try {
    ContextOptions context_options;
    context_options.quiet = true;
    Context context(Backend::kVulkan, context_options);
    const RoundTripStats stats = MeasureEmptyDispatchRoundTrip(context, kRoundTripRuns);
    std::printf("empty dispatch + submit + fence wait on %s: median %.1f us, min %.1f us, max "
                "%.1f us (%d runs)\n",
                context.device_name().c_str(), stats.median_us, stats.min_us, stats.max_us,
                stats.runs);
    engine_ = {{"kernel", "empty-dispatch"},
               {"impl", "vkslam-vulkan"},
               {"device", context.device_name()},
               {"threads", LavapipeThreads(context.device_name())},
               {"width", 0},
               {"height", 0},
               {"runs", stats.runs},
               {"median_ms", stats.median_us * 1e-3},
               {"min_ms", stats.min_us * 1e-3},
               {"max_ms", stats.max_us * 1e-3},
               {"median_us", stats.median_us},
               {"min_us", stats.min_us},
               {"max_us", stats.max_us}};
  } catch (const std::exception& e) {
    Skip("empty-dispatch round trip", e.what());
  }
}

void Bench::MeasureKernels(const ImplSpec& spec) {
  ContextOptions context_options;
  context_options.quiet = true;
  context_options.cpu_threads = spec.cpu_threads;
  std::unique_ptr<Context> context;
  try {
    context = std::make_unique<Context>(spec.backend, context_options);
  } catch (const std::exception& e) {
    Skip(spec.impl, std::string("Context(") + BackendName(spec.backend) + ") threw: " + e.what());
    return;
  }
  if (context->backend() != spec.backend) {
    Skip(spec.impl, std::string("asked for ") + BackendName(spec.backend) + ", got " +
                        BackendName(context->backend()));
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

// The issue's target "Vulkan within 2x of the CPU backend" against the device's own write
// floor: where even vulkan-stream's device time exceeds 2x the CPU kernel (reused output), no
// shader change can meet it on that device.
void Bench::ReportVulkanFloor() {
  bool header = false;
  for (const DepthFrame& frame : frames_) {
    const int width = frame.depth.width;
    const Record* floor = Find("vulkan-stream", "machine", width);
    if (floor == nullptr || floor->device_ms.empty()) continue;
    const double floor_ms = Summarize(floor->device_ms).median;
    for (const std::string kernel : {"normals-cross", "normals-pca5"}) {
      const Record* cpu = Find(kernel, "vkslam-cpu", width);
      const Record* vk = Find(kernel, "vkslam-vulkan", width);
      if (cpu == nullptr || cpu->reuse_wall_ms.empty()) continue;
      if (!header) {
        std::printf("\n== Vulkan floor vs target (Vulkan within 2x of vkslam-cpu, reused "
                    "output; floor = vulkan-stream device median)\n");
        std::printf("%-9s %-14s %10s %10s %10s %12s %10s  %s\n", "size", "kernel", "cpu_ms",
                    "target_ms", "floor_ms", "floor/cpu", "vk_dev_ms", "verdict");
        header = true;
      }
      const double cpu_ms = Summarize(cpu->reuse_wall_ms).median;
      const double vk_ms = vk != nullptr && !vk->reuse_device_ms.empty()
                               ? Summarize(vk->reuse_device_ms).median
                               : NAN;
      const bool feasible = floor_ms <= 2.0 * cpu_ms;
      const std::string verdict =
          feasible ? "floor within target" : "infeasible on this device (floor > 2x cpu)";
      std::printf("%-9s %-14s %10.3f %10.3f %10.3f %12.2f %10.3f  %s\n",
                  Format("%dx%d", width, frame.depth.height).c_str(), kernel.c_str(), cpu_ms,
                  2.0 * cpu_ms, floor_ms, floor_ms / cpu_ms, vk_ms, verdict.c_str());
      ratios_.push_back({{"width", width},
                         {"height", frame.depth.height},
                         {"ours_impl", "vkslam-vulkan"},
                         {"ours_kernel", kernel},
                         {"peer_impl", "vkslam-cpu"},
                         {"peer_threads", cpu->threads},
                         {"peer_reused_output_median_ms", cpu_ms},
                         {"vulkan_stream_floor_device_ms", floor_ms},
                         {"vulkan_reused_output_device_median_ms", vk_ms},
                         {"floor_over_cpu", floor_ms / cpu_ms},
                         {"target_2x_feasible", feasible}});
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

// A context on exactly spec's backend for one section, or null after a Skip saying why not.
std::unique_ptr<Context> Bench::SectionContext(const ImplSpec& spec, const std::string& section) {
  ContextOptions context_options;
  context_options.quiet = true;
  context_options.cpu_threads = spec.cpu_threads;
  std::unique_ptr<Context> context;
  try {
    context = std::make_unique<Context>(spec.backend, context_options);
  } catch (const std::exception& e) {
    Skip(spec.impl + " " + section, std::string("Context(") + BackendName(spec.backend) +
                                        ") threw: " + e.what());
    return nullptr;
  }
  if (context->backend() != spec.backend) {
    Skip(spec.impl + " " + section, std::string("asked for ") + BackendName(spec.backend) +
                                        ", got " + BackendName(context->backend()));
    return nullptr;
  }
  return context;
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

// --- RGB-D odometry ------------------------------------------------------------------------

// Median of the first n values (all of them when there are fewer); NaN when there are none.
double MedianOfFirst(const std::vector<double>& values, size_t n) {
  n = std::min(n, values.size());
  if (n == 0) return NAN;
  return Summarize(std::vector<double>(values.begin(), values.begin() + long(n))).median;
}

std::string FormatOrDash(const char* format, double value) {
  return std::isfinite(value) ? Format(format, value) : "-";
}

json OdometryOptionsJson(const RgbdOdometryOptions& o) {
  auto weighting = [](const RobustWeighting& w) -> json {
    return {{"loss", RobustLossName(w.loss)},
            {"sigma", w.sigma},
            {"huber_k", w.huber_k},
            {"student_t_dof", w.student_t_dof},
            {"estimate_scale", w.estimate_scale}};
  };
  const RgbdAlignmentOptions& a = o.alignment;
  return {{"terms", AlignmentTermsName(a.terms)},
          {"levels", o.frame.levels},
          {"depth_scale", o.frame.depth_scale},
          {"min_depth_m", o.frame.min_depth_m},
          {"max_depth_m", o.frame.max_depth_m},
          {"max_depth_jump_ratio", o.frame.max_depth_jump_ratio},
          {"bilateral", o.frame.bilateral.enabled},
          {"photometric", weighting(a.photometric)},
          {"geometric", weighting(a.geometric)},
          {"max_distance_m", a.max_distance_m},
          {"max_normal_angle_deg", a.max_normal_angle_deg},
          {"geometric_weight", a.geometric_weight},
          {"solver_max_iterations", o.solver.max_iterations},
          {"solver_function_tolerance", o.solver.function_tolerance},
          {"solver_min_inliers", o.solver.min_inliers},
          {"solver_min_inlier_ratio", o.solver.min_inlier_ratio},
          {"solver_max_translation_m", o.solver.max_translation_m},
          {"solver_max_rotation_deg", o.solver.max_rotation_deg},
          {"constant_velocity", o.constant_velocity},
          {"keyframe_max_translation_m", o.keyframe_max_translation_m},
          {"keyframe_max_rotation_deg", o.keyframe_max_rotation_deg},
          {"keyframe_min_inlier_ratio", o.keyframe_min_inlier_ratio},
          {"max_photometric_sigma", o.max_photometric_sigma},
          {"min_geometric_inlier_ratio", o.min_geometric_inlier_ratio}};
}

struct OdometryScore {
  bool scored = false;
  std::string note;  // why the row is not scored
  double ate_rmse_m = NAN;
  size_t ate_poses = 0;
  double rpe_translation_m_per_s = NAN;
  double rpe_rotation_deg_per_s = NAN;
  size_t rpe_pairs = 0;
};

// ATE and RPE over 1 s against the folder's ground truth, interpolated at the estimate's
// (colour) timestamps; only for a row that ran the whole sequence, so that every scored row
// covers the same motion.
OdometryScore ScoreOdometry(const OdometryData& data, const OdometryRow& row) {
  OdometryScore score;
  if (!data.ground_truth_error.empty()) {
    score.note = data.ground_truth_error;
    return score;
  }
  if (size_t(row.frames) < data.folder_frames) {
    score.note = Format("ran %d of the folder's %zu frames; only whole-sequence rows are scored",
                        row.frames, data.folder_frames);
    return score;
  }
  TrajectoryEvaluationOptions eval;
  eval.match = GroundTruthMatch::kInterpolated;
  try {
    const AbsoluteTrajectoryError ate = ComputeAte(data.ground_truth, row.trajectory, eval);
    const RelativePoseError rpe = ComputeRpe(data.ground_truth, row.trajectory,
                                             kOdometryRpeDeltaS, DeltaUnit::kSeconds, eval);
    score.ate_rmse_m = ate.translation_m.rmse;
    score.ate_poses = ate.translation_m.count;
    score.rpe_translation_m_per_s = rpe.translation_m.rmse / kOdometryRpeDeltaS;
    score.rpe_rotation_deg_per_s = rpe.rotation_deg.rmse / kOdometryRpeDeltaS;
    score.rpe_pairs = rpe.translation_m.count;
    score.scored = true;
  } catch (const std::exception& e) {
    score.note = e.what();
  }
  return score;
}

#ifdef VKSLAM_BENCH_HAVE_PEERS
Eigen::Isometry3d PeerToIsometry(const PeerMatrix4& m) {
  Eigen::Matrix4d e;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) e(r, c) = m[size_t(4 * r + c)];
  }
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  // Open3D's chained products drift off SO(3) by rounding; the evaluation assumes a rotation.
  out.linear() =
      Eigen::Quaterniond(Eigen::Matrix3d(e.block<3, 3>(0, 0))).normalized().toRotationMatrix();
  out.translation() = e.block<3, 1>(0, 3);
  return out;
}
#endif

void Bench::MeasureOdometry() {
  if (!options_.odometry) {
    Skip("odometry", "--no-odometry");
    return;
  }
  namespace fs = std::filesystem;
  OdometryData data;
  data.folder = options_.odometry_folder;
  if (!fs::is_directory(data.folder)) {
    Skip("odometry", "folder '" + data.folder + "' not found (--odometry-folder)");
    return;
  }
  // The vulkan rows may be asked for more frames than the others; decode what the longer needs.
  const int asked = std::max(options_.odometry_frames, options_.odometry_vulkan_frames);
  try {
    const std::string associations = data.folder + "/associations.txt";
    // Without an associations file the lists are paired as the TUM tools do.
    const std::vector<TumFrame> all =
        ReadTumRgbdFolder(data.folder, fs::exists(associations) ? associations : "");
    if (all.size() < 2) {
      throw std::runtime_error(Format("%zu associated frames, at least 2 needed", all.size()));
    }
    data.folder_frames = all.size();
    data.frames.assign(all.begin(), all.begin() + long(std::min(all.size(), size_t(asked))));
    const auto start = std::chrono::steady_clock::now();
    for (const TumFrame& f : data.frames) {
      data.rgb.push_back(ReadRgbPng(f.rgb_path));
      data.depth.push_back(ReadDepthPng(f.depth_path));
    }
    data.decode_ms = std::chrono::duration<double, std::milli>(
                         std::chrono::steady_clock::now() - start).count();
  } catch (const std::exception& e) {
    Skip("odometry", "reading '" + data.folder + "': " + e.what());
    return;
  }
  try {
    data.ground_truth = ReadTumTrajectory(data.folder + "/groundtruth.txt");
  } catch (const std::exception& e) {
    data.ground_truth_error = std::string("no ground truth: ") + e.what();
  }
  const int decoded = int(data.frames.size());
  const int frames = std::min(options_.odometry_frames, decoded);
  const int vulkan_frames =
      std::min(decoded, options_.odometry_vulkan_frames > 0
                            ? options_.odometry_vulkan_frames
                            : std::min(options_.odometry_frames, kOdometryVulkanDefaultFrames));
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  std::printf("\n== RGB-D odometry on %s: %d of %zu frames, %dx%d, decoded in %.0f ms before "
              "any timing; TUM fr1 intrinsics %.1f %.1f %.1f %.1f, depth scale %.0f\n",
              data.folder.c_str(), decoded, data.folder_frames, data.rgb[0].width,
              data.rgb[0].height, data.decode_ms, k.fx, k.fy, k.cx, k.cy, kTumDepthScale);
  std::printf("(each vkslam row: one untimed warm-up pass (cpu: all its frames; vulkan: the first "
              "%d), then one timed pass from frame 0; cpu and Open3D rows %d frames%s; ground "
              "truth interpolated at the colour timestamps)\n",
              kOdometryVulkanWarmupFrames, frames,
              options_.run_vulkan ? Format(", vulkan rows %d", vulkan_frames).c_str() : "");
  odometry_ = {{"folder", data.folder},
               {"folder_frames", data.folder_frames},
               {"decoded_frames", decoded},
               {"decode_ms", data.decode_ms},
               {"width", data.rgb[0].width},
               {"height", data.rgb[0].height},
               {"intrinsics", {k.fx, k.fy, k.cx, k.cy}},
               {"depth_scale", kTumDepthScale},
               {"frames", frames},
               {"vulkan_frames", vulkan_frames},
               {"vulkan_warmup_frames", kOdometryVulkanWarmupFrames},
               {"timed", "vkslam: OdometryFrameResult::frame_ms (RgbdFrame: upload, pyramid, "
                         "gradients, normals) and solve_ms (every evaluation + Ceres), per frame "
                         "1..frames-1, total = their sum; Open3D: per pair, RGBDImage creation "
                         "of the new frame + ComputeRGBDOdometry. PNG decoding untimed."},
               {"accuracy", "ground truth interpolated at the colour timestamps "
                            "(GroundTruthMatch::kInterpolated, max gap 0.02 s); ATE RMSE after "
                            "rigid alignment; RPE RMSE over 1 s (DeltaUnit::kSeconds); only rows "
                            "that ran every frame of the folder"}};
  if (!data.ground_truth_error.empty()) Skip("odometry accuracy", data.ground_truth_error);

  if (options_.run_cpu) {
    MeasureVkslamOdometry({"vkslam-cpu", Backend::kCpu, options_.cpu_threads},
                          {AlignmentTerms::kPhotometric, AlignmentTerms::kHybrid}, frames, data);
    // Open3D's figure in the issue is single-threaded.
    MeasureVkslamOdometry({"vkslam-cpu-1t", Backend::kCpu, 1}, {AlignmentTerms::kHybrid}, frames,
                          data);
  }
  if (options_.run_vulkan) {
    MeasureVkslamOdometry({"vkslam-vulkan", Backend::kVulkan, 0},
                          {AlignmentTerms::kPhotometric, AlignmentTerms::kHybrid}, vulkan_frames,
                          data);
  }
  MeasurePeerOdometry(data);
  ReportOdometry(data);
}

void Bench::MeasureVkslamOdometry(const ImplSpec& spec, const std::vector<AlignmentTerms>& modes,
                                  int frames, const OdometryData& data) {
  const std::unique_ptr<Context> context = SectionContext(spec, "odometry");
  if (!context) return;
  const bool is_vulkan = spec.backend == Backend::kVulkan;
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  for (AlignmentTerms terms : modes) {
    RgbdOdometryOptions options;
    options.alignment.terms = terms;
    options.frame.depth_scale = kTumDepthScale;
    OdometryRow row;
    row.impl = spec.impl;
    row.mode = AlignmentTermsName(terms);
    row.device = context->device_name();
    row.threads = is_vulkan ? LavapipeThreads(context->device_name()) : context->cpu_threads();
    row.frames = frames;
    row.warmup_frames = is_vulkan ? std::min(frames, kOdometryVulkanWarmupFrames) : frames;
    row.keyframes = 0;
    json per_frame = json::array();
    try {
      {
        // Its own tracker, so that the timed pass starts from frame 0 as a fresh run does.
        RgbdOdometry warmup(*context, k, options);
        for (int i = 0; i < row.warmup_frames; ++i) {
          warmup.Track(data.rgb[size_t(i)], data.depth[size_t(i)],
                       data.frames[size_t(i)].rgb_timestamp_s);
        }
      }
      RgbdOdometry odometry(*context, k, options);
      for (int i = 0; i < frames; ++i) {
        const OdometryFrameResult r = odometry.Track(data.rgb[size_t(i)], data.depth[size_t(i)],
                                                     data.frames[size_t(i)].rgb_timestamp_s);
        row.keyframes += r.new_keyframe ? 1 : 0;
        if (r.first) continue;
        row.frame_ms.push_back(r.frame_ms);
        row.solve_ms.push_back(r.solve_ms);
        row.total_ms.push_back(r.frame_ms + r.solve_ms);
        row.evaluations.push_back(r.solve.evaluations);
        row.refused += r.tracked ? 0 : 1;
        per_frame.push_back({{"frame", i},
                             {"timestamp_s", r.timestamp_s},
                             {"tracked", r.tracked},
                             {"failure", DenseSolveFailureName(r.solve.failure)},
                             {"new_keyframe", r.new_keyframe},
                             {"iterations", r.solve.iterations},
                             {"evaluations", r.solve.evaluations},
                             {"inlier_ratio", r.solve.inlier_ratio},
                             {"photometric_sigma", r.photometric_sigma},
                             {"geometric_inlier_ratio", r.geometric_inlier_ratio},
                             {"frame_ms", r.frame_ms},
                             {"solve_ms", r.solve_ms}});
        if (!r.tracked) per_frame.back()["message"] = r.solve.message;
      }
      row.trajectory = odometry.trajectory();
    } catch (const Error& e) {
      Skip(spec.impl + " odometry " + row.mode,
           std::string(CategoryName(e.category())) + ": " + e.what());
      continue;
    } catch (const std::exception& e) {
      Skip(spec.impl + " odometry " + row.mode, e.what());
      continue;
    }
    row.settings = OdometryOptionsJson(options);
    row.settings["per_frame"] = per_frame;
    const double total = MedianOfFirst(row.total_ms, row.total_ms.size());
    std::printf("  %-14s %-12s %3d frames (warm-up %d): median frame %.2f + solve %.2f ms, "
                "total %.2f ms (%.1f Hz), %.0f evaluations, refused %d, keyframes %d\n",
                row.impl.c_str(), row.mode.c_str(), row.frames, row.warmup_frames,
                MedianOfFirst(row.frame_ms, row.frame_ms.size()),
                MedianOfFirst(row.solve_ms, row.solve_ms.size()), total, 1000.0 / total,
                MedianOfFirst(row.evaluations, row.evaluations.size()), row.refused,
                row.keyframes);
    odometry_rows_.push_back(std::move(row));
  }
}

void Bench::MeasurePeerOdometry(const OdometryData& data) {
#ifdef VKSLAM_BENCH_HAVE_PEERS
  if (!options_.peers) {
    Skip("odometry peers", "--no-peers");
    return;
  }
  const int frames = std::min(options_.odometry_frames, int(data.frames.size()));
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  std::vector<PeerRgbdFrame> peer_frames;
  for (int i = 0; i < frames; ++i) {
    PeerRgbdFrame p;
    p.width = data.rgb[size_t(i)].width;
    p.height = data.rgb[size_t(i)].height;
    p.rgb = reinterpret_cast<const uint8_t*>(data.rgb[size_t(i)].data.data());
    p.depth = data.depth[size_t(i)].data.data();
    p.depth_scale = kTumDepthScale;
    p.fx = k.fx, p.fy = k.fy, p.cx = k.cx, p.cy = k.cy;
    p.timestamp_s = data.frames[size_t(i)].rgb_timestamp_s;  // as ours: the colour time
    peer_frames.push_back(p);
  }
  for (Open3dOdometryTerm term : {Open3dOdometryTerm::kColor, Open3dOdometryTerm::kHybrid}) {
    const std::string mode = term == Open3dOdometryTerm::kColor ? "color" : "hybrid";
    Open3dOdometryOptions options;
    options.term = term;
    OdometrySequenceResult result;
    try {
      result = RunOpen3dRgbdOdometrySequence(peer_frames, options);
    } catch (const std::exception& e) {
      Skip("open3d odometry " + mode, e.what());
      continue;
    }
    OdometryRow row;
    row.impl = "open3d";
    row.mode = mode;
    row.device = "cpu (" + cpu_model_ + ")";
    row.threads = result.threads;
    row.frames = frames;
    row.total_ms = result.wall_ms;
    row.refused = result.failures;
    for (size_t i = 0; i < result.T_world_camera.size(); ++i) {
      row.trajectory.push_back({result.timestamps_s[i], PeerToIsometry(result.T_world_camera[i])});
    }
    row.settings["version"] = result.version;
    for (const auto& kv : result.settings) row.settings[kv.first] = kv.second;
    row.settings["first_frame_ms"] = result.first_frame_ms;
    row.settings["success"] = result.success;
    const double total = MedianOfFirst(row.total_ms, row.total_ms.size());
    std::printf("  %-14s %-12s %3d frames (no warm-up): median per pair %.2f ms (%.1f Hz), "
                "%d threads, %d pairs failed; %s\n",
                row.impl.c_str(), mode.c_str(), frames, total, 1000.0 / total, result.threads,
                result.failures, result.version.c_str());
    odometry_rows_.push_back(std::move(row));
  }
#else
  (void)data;
  Skip("odometry peers", "built with VKSLAM_BENCH_PEERS=OFF");
#endif
}

void Bench::ReportOdometry(const OdometryData& data) {
  std::printf("\n== RGB-D odometry results (ms per frame, medians over frames 1..n-1; total = "
              "frame + solve of one frame, Open3D: one pair; Hz = 1000 / median total; accuracy "
              "vs groundtruth.txt interpolated at the colour timestamps: ATE RMSE, RPE RMSE over "
              "%.0f s; only rows that ran all %zu frames)\n",
              kOdometryRpeDeltaS, data.folder_frames);
  std::printf("%-14s %-12s %4s %6s %5s %9s %9s %9s %7s %6s %7s %4s %8s %8s %9s\n", "impl", "mode",
              "thr", "frames", "warm", "frame_ms", "solve_ms", "total_ms", "Hz", "evals",
              "refused", "kf", "ATE_m", "RPE_m/s", "RPE_deg/s");
  json rows = json::array();
  for (const OdometryRow& row : odometry_rows_) {
    const size_t n = row.total_ms.size();
    const double frame = MedianOfFirst(row.frame_ms, n);
    const double solve = MedianOfFirst(row.solve_ms, n);
    const double total = MedianOfFirst(row.total_ms, n);
    const double evaluations = MedianOfFirst(row.evaluations, n);
    const OdometryScore score = ScoreOdometry(data, row);
    std::printf("%-14s %-12s %4d %6d %5d %9s %9s %9.2f %7.1f %6s %7d %4s %8s %8s %9s\n",
                row.impl.c_str(), row.mode.c_str(), row.threads, row.frames, row.warmup_frames,
                FormatOrDash("%.2f", frame).c_str(), FormatOrDash("%.2f", solve).c_str(), total,
                1000.0 / total, FormatOrDash("%.0f", evaluations).c_str(), row.refused,
                row.keyframes < 0 ? "-" : Format("%d", row.keyframes).c_str(),
                FormatOrDash("%.4f", score.ate_rmse_m).c_str(),
                FormatOrDash("%.4f", score.rpe_translation_m_per_s).c_str(),
                FormatOrDash("%.3f", score.rpe_rotation_deg_per_s).c_str());
    double evaluations_mean = 0.0;
    for (double e : row.evaluations) evaluations_mean += e / double(row.evaluations.size());
    json accuracy = {{"scored", score.scored}};
    if (score.scored) {
      accuracy["ate_rmse_m"] = score.ate_rmse_m;
      accuracy["ate_poses"] = score.ate_poses;
      accuracy["rpe_delta_s"] = kOdometryRpeDeltaS;
      accuracy["rpe_translation_rmse_m_per_s"] = score.rpe_translation_m_per_s;
      accuracy["rpe_rotation_rmse_deg_per_s"] = score.rpe_rotation_deg_per_s;
      accuracy["rpe_pairs"] = score.rpe_pairs;
    } else {
      accuracy["note"] = score.note;
    }
    json entry = {{"impl", row.impl},
                  {"mode", row.mode},
                  {"device", row.device},
                  {"threads", row.threads},
                  {"frames", row.frames},
                  {"warmup_frames", row.warmup_frames},
                  {"timed_frames", n},
                  {"median_total_ms", total},
                  {"hz", 1000.0 / total},
                  {"refused", row.refused},
                  {"total_ms", row.total_ms},
                  {"accuracy", accuracy},
                  {"settings", row.settings}};
    if (!row.frame_ms.empty()) {
      entry["median_frame_ms"] = frame;
      entry["median_solve_ms"] = solve;
      entry["median_evaluations"] = evaluations;
      entry["mean_evaluations"] = evaluations_mean;
      entry["keyframes"] = row.keyframes;
      entry["frame_ms"] = row.frame_ms;
      entry["solve_ms"] = row.solve_ms;
    }
    rows.push_back(entry);
  }
  odometry_["rows"] = rows;

  auto find = [&](const std::string& impl, const std::string& mode) -> const OdometryRow* {
    for (const OdometryRow& r : odometry_rows_) {
      if (r.impl == impl && r.mode == mode) return &r;
    }
    return nullptr;
  };
  // Both medians over the frames both rows ran (the vulkan rows run fewer), so a ratio compares
  // the same motion.
  json ratios = json::array();
  bool header = false;
  auto ratio = [&](const OdometryRow* ours, const OdometryRow* other) {
    if (ours == nullptr || other == nullptr) return;
    const int common = std::min(ours->frames, other->frames);
    const double ours_ms = MedianOfFirst(ours->total_ms, size_t(common - 1));
    const double other_ms = MedianOfFirst(other->total_ms, size_t(common - 1));
    if (!header) {
      std::printf("\nratios, per-frame median total, both over the frames both rows ran (< 1: "
                  "the first faster)\n");
      header = true;
    }
    const std::string a = Format("%s %s (%d)", ours->impl.c_str(), ours->mode.c_str(),
                                 ours->threads);
    const std::string b = Format("%s %s (%d)", other->impl.c_str(), other->mode.c_str(),
                                 other->threads);
    std::printf("ratio %-32s / %-28s = %8.3f  (%.2f / %.2f ms, frames 1..%d)\n", a.c_str(),
                b.c_str(), ours_ms / other_ms, ours_ms, other_ms, common - 1);
    ratios.push_back({{"ours_impl", ours->impl},
                      {"ours_mode", ours->mode},
                      {"ours_threads", ours->threads},
                      {"ours_median_total_ms", ours_ms},
                      {"other_impl", other->impl},
                      {"other_mode", other->mode},
                      {"other_threads", other->threads},
                      {"other_median_total_ms", other_ms},
                      {"frames", common},
                      {"ratio", ours_ms / other_ms}});
  };
  for (const std::string ours : {"vkslam-cpu", "vkslam-cpu-1t", "vkslam-vulkan"}) {
    ratio(find(ours, "hybrid"), find("open3d", "hybrid"));
  }
  for (const std::string ours : {"vkslam-cpu", "vkslam-vulkan"}) {
    ratio(find(ours, "photometric"), find("open3d", "color"));
  }
  for (const std::string mode : {"photometric", "hybrid"}) {
    ratio(find("vkslam-vulkan", mode), find("vkslam-cpu", mode));
  }
  odometry_["ratios"] = ratios;
}

// Fixtures for tests: PCL OrganizedMultiPlaneSegmentation on every bundled depth frame, with
// the PCL settings of the bench rows. Deterministic (PCL's classes here are single-threaded and
// draw no random numbers); paths in the JSON are relative to the repository.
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
  const PclPlaneOptions options;
  for (const fs::path& path : depth_files) {
    DepthFrame frame;
    frame.depth = ReadDepthPng(path.string());
    frame.intrinsics = TumFreiburg1Intrinsics();
    frame.depth_scale = 5000.f;
    const PeerPlaneResult result =
        RunPclOrganizedPlanes(ToPeerFrame(frame), options, /*include_normals=*/false, 0, 1);
    const std::string sequence = path.parent_path().parent_path().filename().string();
    const std::string stem = sequence + "_" + path.stem().string() + "_pcl_omps";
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
        {"generator", "vkslam-bench --dump-pcl-planes (bench/bench_main.cpp DumpPclPlanes)"},
        {"peer", result.version},
        {"source", "tests/data/" + sequence + "/depth/" + path.filename().string()},
        {"width", frame.depth.width},
        {"height", frame.depth.height},
        {"depth_scale", frame.depth_scale},
        {"intrinsics", {frame.intrinsics.fx, frame.intrinsics.fy, frame.intrinsics.cx,
                        frame.intrinsics.cy}},
        {"cloud", "organized, x = (u - cx) z / fx, y = (v - cy) z / fy, z = d / depth_scale, "
                  "NaN where d = 0"},
        {"settings", settings},
        {"labels_png", labels_path.filename().string()},
        {"labels", "16-bit PNG, 0 = no region, k = regions[k - 1] in segmentAndRefine's order; "
                   "inliers = pixels with that label; pcl_inlier_indices = the size of PCL's "
                   "inlier list (refine can list a pixel twice)"},
        {"coefficients", "a x + b y + c z + d = 0, camera frame, metres, as PCL returns them"},
        {"regions", regions}};
    std::ofstream file(json_path);
    file << out.dump(2) << "\n";
    file.close();
    if (!file) throw std::runtime_error("cannot write '" + json_path.string() + "'");
    std::printf("%s: %zu regions -> %s, %s\n", path.string().c_str(), result.planes.size(),
                labels_path.string().c_str(), json_path.string().c_str());
  }
  return 0;
#else
  (void)dir;
  throw std::runtime_error("--dump-pcl-planes needs a build with -DVKSLAM_BENCH_PEERS=ON (PCL)");
#endif
}

void Bench::WriteJson() const {
  if (options_.json_path.empty()) return;
  json out = meta_;
  json records = json::array();
  for (const Record& r : records_) records.push_back(r.ToJson());
  if (!engine_.empty()) records.push_back(engine_);
  out["records"] = records;
  out["ratios"] = ratios_;
  out["accuracy"] = accuracy_;
  out["plane_quality"] = plane_quality_;
  out["odometry"] = odometry_;
  out["registration"] = registration_;
  out["skipped"] = skipped_;
  std::ofstream file(options_.json_path);
  file << out.dump(2) << "\n";
  if (!file) throw std::runtime_error("cannot write JSON to '" + options_.json_path + "'");
  std::printf("\nwrote %s\n", options_.json_path.c_str());
}

int Bench::Run() {
  // The bench picks backends itself; the library's environment override would mislabel rows.
  if (std::getenv("VKSLAM_BACKEND") != nullptr) {
    std::printf("note: ignoring VKSLAM_BACKEND=%s (use --backends)\n", std::getenv("VKSLAM_BACKEND"));
    unsetenv("VKSLAM_BACKEND");
  }
  PrintHeader();
  LoadFrames();

  {
    ContextOptions probe_options;
    probe_options.quiet = true;
    probe_options.cpu_threads = options_.cpu_threads;
    Context probe(Backend::kCpu, probe_options);
    default_threads_ = probe.cpu_threads();
  }
  meta_["vkslam_cpu_threads"] = default_threads_;
  MeasureMachineLimits();
  MeasureEngine();

  std::printf("\n== Kernels (%d warm-up calls, then %d timed calls each, wall = full call)\n",
              kWarmupCalls, options_.runs);
  std::vector<ImplSpec> impls;
  if (options_.run_cpu) {
    impls.push_back({"vkslam-cpu", Backend::kCpu, options_.cpu_threads});
    impls.push_back({"vkslam-cpu-1t", Backend::kCpu, 1});
  }
  if (options_.run_vulkan) impls.push_back({"vkslam-vulkan", Backend::kVulkan, 0});
  for (const ImplSpec& spec : impls) MeasureKernels(spec);

  MeasurePeers();
  MeasurePlanes();
  MeasureOdometry();
  if (options_.registration) {
    RegistrationBenchOptions r;
    r.test_data = VKSLAM_BENCH_TEST_DATA;
    r.backends.clear();
    if (options_.run_cpu) r.backends.push_back("cpu");
    if (options_.run_vulkan) r.backends.push_back("vulkan");
    r.runs = options_.quick ? 1 : 3;
    r.peers = options_.peers;
    r.quick = options_.quick;
    r.device_nearest = options_.device_nearest;
    registration_ = RunRegistrationBench(r);
  } else {
    Skip("registration", "--no-registration");
  }

  std::printf("\n== Results (times in ms; GB/s = bytes_moved / median; %%BW = GB/s / bandwidth "
              "limit for the thread count)\n");
  // Group the table by size, then kernel, keeping the run order of implementations.
  std::vector<Record> table = records_;
  auto rank = [](const Record& r) {
    static const std::vector<std::string> order = {
        "memcpy",       "triad",        "first-touch", "vulkan-stream", "normals-cross", "normals-pca3",
        "normals-pca5", "normals-pca7", "pyramid-3l",  "normals", "planes-tum", "planes-seg-tum",
        "planes-synth", "planes-seg-synth"};
    const auto it = std::find(order.begin(), order.end(), r.kernel);
    return std::make_pair(r.impl == "machine" ? -1 : r.width * 100000 + r.height,
                          static_cast<int>(it - order.begin()));
  };
  std::stable_sort(table.begin(), table.end(),
                   [&](const Record& a, const Record& b) { return rank(a) < rank(b); });
  PrintTable(table);
  ReportRatios();
  ReportVulkanFloor();
  ReportAccuracy();
  WriteJson();
  return 0;
}

}  // namespace
}  // namespace bench
}  // namespace vkslam

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress stays in order with stderr when piped
  try {
    const vkslam::bench::Options options = vkslam::bench::ParseArgs(argc, argv);
    if (!options.dump_pcl_planes_dir.empty()) {
      return vkslam::bench::DumpPclPlanes(options.dump_pcl_planes_dir);
    }
    vkslam::bench::Bench bench(options);
    return bench.Run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vkslam-bench: %s\n", e.what());
    return 1;
  }
}
