// vkslam-bench's command line (bench.h), parsed with CLI11 as tools/cli does.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>

#include "bench.h"

namespace vkslam {
namespace bench {

Options ParseArgs(int argc, char** argv) {
  Options options;
  CLI::App app(
      "vkslam-bench: machine limits, engine overhead, vkslam kernels per backend, planes, RGB-D "
      "odometry, nearest neighbours and registration (and PCL / Open3D when built in), in one "
      "run. See bench/README.md.",
      "vkslam-bench");
  app.option_defaults()->always_capture_default();
  app.add_flag("--quick", options.quick,
               "VGA only, 5 timed runs (3 for Open3D), TUM registration pair only (demo)");
  app.add_option("--runs", options.runs, "timed runs per vkslam / PCL measurement")
      ->check(CLI::Range(1, 100000));
  app.add_option("--open3d-runs", options.open3d_runs,
                 "timed runs for Open3D EstimateNormals (it is slow)")
      ->check(CLI::Range(1, 100000));
  app.add_option("--threads", options.cpu_threads,
                 "OpenMP threads of the vkslam-cpu backend (0: its default)")
      ->check(CLI::Range(1, 100000));
  std::string backends = "cpu,vulkan";
  app.add_option("--backends", backends, "comma-separated subset of cpu,vulkan");
  app.add_option("--depth", options.depth_path, "16-bit TUM depth PNG");
  app.add_option("--json", options.json_path,
                 "write every measurement as JSON to FILE (default: " VKSLAM_BENCH_RESULTS_DIR
                 "/<device>-<YYYY-MM-DD>.json, written atomically)");
  app.add_flag(
      "--no-json", [&](int64_t) { options.write_json = false; }, "write no JSON file");
  app.add_flag("--busy", options.busy,
               "keep one core busy with a spinning process while everything is measured (CPU "
               "contention, as other nodes on a robot); recorded in the JSON meta");
  app.add_flag(
      "--no-peers", [&](int64_t) { options.peers = false; },
      "skip PCL / Open3D even when built in");
  app.add_flag(
      "--no-planes", [&](int64_t) { options.planes = false; }, "skip the plane-extraction rows");
  app.add_flag(
      "--no-odometry", [&](int64_t) { options.odometry = false; }, "skip the RGB-D odometry rows");
  app.add_flag(
      "--no-registration", [&](int64_t) { options.registration = false; },
      "skip the nearest-neighbour, registration and stage rows");
  app.add_flag(
      "--no-wide-baseline", [&](int64_t) { options.wide_baseline = false; },
      "skip the wide-baseline RGB-D pairs (0.25-3 s apart, against Open3D when built in)");
  app.add_flag(
      "--no-pose-graphs", [&](int64_t) { options.pose_graphs = false; },
      "skip the pose-graph optimisation of the benchmark graphs (../shared/data/pose_graphs)");
  app.add_option(
      "--pose-graph", options.pose_graph_names,
      "pose-graph section: only this graph (file name, e.g. sphere2500.g2o; repeatable)");
  app.add_option("--open3d-uncapped", options.open3d_uncapped,
                 "pose-graph section: run Open3D on this graph without the time cap, at its "
                 "default 100 iterations per pass (sphere2500: minutes; repeatable)");
  app.add_flag(
      "--no-tsdf", [&](int64_t) { options.tsdf = false; },
      "skip TSDF fusion against Open3D's ScalableTSDFVolume (the odometry folder, true poses)");
  app.add_flag(
      "--no-slam", [&](int64_t) { options.slam = false; },
      "skip RGB-D SLAM against the odometry alone (the odometry folder and the 15 Hz part)");
  const std::map<std::string, DeviceNearestStructure> structures = {
      {"auto", DeviceNearestStructure::kAuto},
      {"grid", DeviceNearestStructure::kGrid},
      {"tree", DeviceNearestStructure::kTree}};
  app.add_option("--device-nearest", options.device_nearest,
                 "what the vulkan registrations' nearest search walks: auto|grid|tree (auto: the "
                 "tree on a CPU device, the grid on a GPU)")
      ->transform(CLI::CheckedTransformer(structures))
      ->default_str("auto");
  app.add_option("--odometry-folder", options.odometry_folder,
                 "TUM RGB-D folder with groundtruth.txt");
  // One frame only builds the first keyframe: nothing would be solved or timed.
  app.add_option("--odometry-frames", options.odometry_frames,
                 "frames of the folder the CPU and Open3D odometry rows track (>= 2)")
      ->check(CLI::Range(2, 100000));
  app.add_option("--odometry-vulkan-frames", options.odometry_vulkan_frames,
                 "frames the vulkan odometry rows track (default: min(--odometry-frames, " +
                     std::to_string(kOdometryVulkanDefaultFrames) + "))")
      ->check(CLI::Range(2, 100000))
      ->default_str("");
  app.add_option("--dump-pcl-planes", options.dump_pcl_planes_dir,
                 "only write PCL OrganizedMultiPlaneSegmentation labels (16-bit PNG) and regions "
                 "(JSON) for each " VKSLAM_BENCH_TEST_DATA "/*/depth/*.png and each shared frame "
                 "of tests/support/shared_plane_frames.h into DIR, then exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    std::exit(app.exit(e));  // --help: the usage and 0; a bad option: its message and non-zero
  }

  options.run_cpu = options.run_vulkan = false;
  std::stringstream list(backends);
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
  if (options.quick) {
    if (app.count("--runs") == 0) options.runs = 5;
    if (app.count("--open3d-runs") == 0) options.open3d_runs = 3;
  }
  return options;
}

}  // namespace bench
}  // namespace vkslam
