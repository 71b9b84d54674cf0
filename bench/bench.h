// The vkslam-bench harness shared by its sections: the options, the constants of the
// measurements, and the Bench object whose methods are the sections. One file per section:
//   limits_bench.cpp    machine limits (memory bandwidth, Vulkan stream and load floors)
//   engine_bench.cpp    engine overhead (empty dispatch round trip)
//   normals_bench.cpp   normals and pyramid kernels, PCL / Open3D normals, ratios, accuracy
//   planes_bench.cpp    plane extraction (and the PCL plane fixtures)
//   plane_cover_bench.cpp  plane coverage of PCL's regions on every shared frame
//   pose_graph_bench.cpp   pose-graph optimisation on the benchmark graphs
//   slam_bench.cpp         RGB-D SLAM against the odometry alone
//   tsdf_bench.cpp         TSDF fusion against Open3D's ScalableTSDFVolume
//   odometry_bench.cpp  RGB-D odometry over a TUM folder
//   registration_bench.cpp, nearest_bench.cpp, registration_stages_bench.cpp  (free functions,
//                       registration_bench.h)
//   bench.cpp           the run: header, frames, sections in order, tables, JSON
// Times are milliseconds of std::chrono::steady_clock (bench_common.h).
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench_common.h"
#include "vkslam/engine/context.h"
#include "vkslam/host/io/trajectory.h"
#include "vkslam/host/io/tum_dataset.h"
#include "vkslam/host/odometry/rgbd_odometry.h"
#include "vkslam/kernels/core/image.h"
#include "vkslam/kernels/image/normals.h"
#include "vkslam/kernels/search/spatial_grid.h"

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
#ifndef VKSLAM_BENCH_RESULTS_DIR
#define VKSLAM_BENCH_RESULTS_DIR "bench/results"
#endif

namespace vkslam {
namespace bench {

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
  // Where the JSON goes; empty: VKSLAM_BENCH_RESULTS_DIR/<device>-<YYYY-MM-DD>.json (ResultsPath).
  std::string json_path;
  bool write_json = true;  // --no-json: print only
  // --busy: one process spins for the whole run (bench.cpp), as other nodes of a robot would.
  bool busy = false;
  std::string depth_path = VKSLAM_BENCH_DEFAULT_DEPTH;
  bool run_cpu = true;
  bool run_vulkan = true;
  bool peers = true;
  bool planes = true;
  bool odometry = true;
  bool registration = true;
  bool wide_baseline = true;  // wide_baseline_bench.h
  bool pose_graphs = true;    // pose_graph_bench.h
  std::vector<std::string> pose_graph_names;  // --pose-graph: only these
  std::vector<std::string> open3d_uncapped;   // --open3d-uncapped
  bool slam = true;           // slam_bench.h
  bool tsdf = true;           // tsdf_bench.h
  // The structure ICP's nearest search walks on the Vulkan backend (ContextOptions).
  DeviceNearestStructure device_nearest = DeviceNearestStructure::kAuto;
  std::string odometry_folder = VKSLAM_BENCH_ODOMETRY_FOLDER;
  int odometry_frames = kOdometryDefaultFrames;
  int odometry_vulkan_frames = 0;  // 0: min(odometry_frames, kOdometryVulkanDefaultFrames)
  std::string dump_pcl_planes_dir;  // non-empty: write PCL plane fixtures there and exit
};

// The default results file: `dir`/<device>-<date>.json with the device name lowercased and every
// run of characters other than [a-z0-9] turned into one '-' (no leading or trailing '-'), and
// the date as YYYY-MM-DD (UTC).
std::string ResultsPath(const std::string& dir, const std::string& device,
                        const std::string& date_utc);

// Parses the command line (CLI11); --help prints every option and exits 0. Throws
// std::runtime_error on a bad option, naming it and the rule.
Options ParseArgs(int argc, char** argv);

// Worker threads lavapipe uses (LP_NUM_THREADS, else one per hardware thread); 0 for devices
// that are not CPU implementations.
int LavapipeThreads(const std::string& device_name);

// The settings of a normals call, as the JSON records them (normals and plane rows).
json NormalSettings(const NormalOptions& o);

// --dump-pcl-planes (planes_bench.cpp): writes the fixtures and returns the exit status.
int DumpPclPlanes(const std::string& dir);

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

// A frame for the plane rows: depth, and for synthetic frames the ground-truth plane ids.
struct PlaneFrame {
  std::string name;  // "tum" or "synth": the suffix of the record's kernel name
  DepthFrame frame;
  // Ground-truth plane id per pixel where the depth is valid (0 elsewhere); empty for real
  // frames.
  std::vector<uint16_t> truth;
  std::string description;
};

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
  // What the default results file is named after (PrintHeader): the first usable vulkan device
  // when that backend runs, else the CPU model.
  std::string results_device_;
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
  json wide_baseline_ = json::object();
  json plane_cover_ = json::object();
  json pose_graph_ = json::object();
  json slam_ = json::object();
  json tsdf_ = json::object();
  std::vector<OdometryRow> odometry_rows_;
  // Plane label images kept for the quality comparison, keyed by "impl/kernel".
  std::map<std::string, PlaneOutput> plane_outputs_;
  // VGA outputs kept for the accuracy comparison, keyed by "impl/kernel".
  std::map<std::string, NormalMap> vga_ours_;
#ifdef VKSLAM_BENCH_HAVE_PEERS
  std::map<std::string, PeerResult> vga_peers_;
#endif
};

}  // namespace bench
}  // namespace vkslam
