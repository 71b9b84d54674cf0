// vkslam-bench's run (bench.h): the header lines, the frames, the sections in order, the
// results table and the JSON file.
#include "bench.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "busy.h"
#include "machine_limits.h"
#include "plane_cover_bench.h"
#include "pose_graph_bench.h"
#include "registration_bench.h"
#include "slam_bench.h"
#include "tsdf_bench.h"
#include "vkslam/engine/probe/diagnostics.h"
#include "vkslam/host/io/atomic_file.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/kernels/core/camera.h"
#include "wide_baseline_bench.h"

namespace vkslam {
namespace bench {
namespace {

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

}  // namespace

std::string ResultsPath(const std::string& dir, const std::string& device,
                        const std::string& date_utc) {
  std::string name;
  for (const char c : device) {
    const char lower = char(std::tolower(static_cast<unsigned char>(c)));
    if ((lower >= 'a' && lower <= 'z') || (lower >= '0' && lower <= '9')) {
      name += lower;
    } else if (!name.empty() && name.back() != '-') {
      name += '-';
    }
  }
  while (!name.empty() && name.back() == '-') name.pop_back();
  if (name.empty()) name = "unknown-device";
  return (std::filesystem::path(dir) / (name + "-" + date_utc.substr(0, 10) + ".json")).string();
}

int LavapipeThreads(const std::string& device_name) {
  if (device_name.find("llvmpipe") == std::string::npos) return 0;
  if (const char* env = std::getenv("LP_NUM_THREADS")) return std::atoi(env);
  return static_cast<int>(std::thread::hardware_concurrency());
}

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
  results_device_ = cpu_model_;
  if (options_.run_vulkan) {
    for (const DeviceInfo& d : devices) {
      if (d.usable) {
        results_device_ = d.name;
        break;
      }
    }
  }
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

// A context on exactly spec's backend for one section, or null after a Skip saying why not.
std::unique_ptr<Context> Bench::SectionContext(const ImplSpec& spec, const std::string& section) {
  ContextOptions context_options;
  context_options.quiet = true;
  context_options.cpu_threads = spec.cpu_threads;
  std::unique_ptr<Context> context;
  try {
    context = std::make_unique<Context>(spec.backend, context_options);
  } catch (const std::exception& e) {
    Skip(spec.impl + " " + section,
         std::string("Context(") + EnumName(spec.backend) + ") threw: " + e.what());
    return nullptr;
  }
  if (context->backend() != spec.backend) {
    Skip(spec.impl + " " + section, std::string("asked for ") + EnumName(spec.backend) + ", got " +
                                        EnumName(context->backend()));
    return nullptr;
  }
  return context;
}

void Bench::WriteJson() const {
  if (!options_.write_json) return;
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
  out["wide_baseline"] = wide_baseline_;
  out["plane_cover"] = plane_cover_;
  out["pose_graph"] = pose_graph_;
  out["slam"] = slam_;
  out["tsdf"] = tsdf_;
  out["skipped"] = skipped_;
  std::string path = options_.json_path;
  if (path.empty()) {
    path = ResultsPath(VKSLAM_BENCH_RESULTS_DIR, results_device_,
                       meta_["date_utc"].get<std::string>());
    std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  }
  WriteFileAtomically(path, [&](std::ostream& file) { file << out.dump(2) << "\n"; });
  std::printf("\nwrote %s\n", path.c_str());
}

int Bench::Run() {
  // The bench picks backends itself; the library's environment override would mislabel rows.
  if (std::getenv("VKSLAM_BACKEND") != nullptr) {
    std::printf("note: ignoring VKSLAM_BACKEND=%s (use --backends)\n", std::getenv("VKSLAM_BACKEND"));
    unsetenv("VKSLAM_BACKEND");
  }
  PrintHeader();
  // Started before the first measurement, stopped after the last (at the end of Run).
  std::unique_ptr<BusyProcess> busy;
  if (options_.busy) {
    busy = std::make_unique<BusyProcess>();
    std::printf("busy: one child process spins for the whole run (--busy)\n");
  }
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
  if (options_.planes && options_.run_cpu) {
    PlaneCoverBenchOptions c;
    c.shared_dir = std::filesystem::path(options_.odometry_folder).parent_path().string();
    c.fixture_dir = std::string(VKSLAM_BENCH_TEST_DATA) + "/pcl_omps";
    c.cpu_threads = options_.cpu_threads;
    plane_cover_ = RunPlaneCoverBench(c);
  }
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
  if (options_.wide_baseline) {
    WideBaselineBenchOptions w;
    // The odometry folder and the 15 Hz part beside it (../shared/data).
    const std::filesystem::path odometry = options_.odometry_folder;
    w.folders = {odometry.string(), (odometry.parent_path() / "tum_fr1_rpy_mid_15hz").string()};
    w.peers = options_.peers;
    w.quick = options_.quick;
    wide_baseline_ = RunWideBaselineBench(w);
  } else {
    Skip("wide-baseline", "--no-wide-baseline");
  }

  if (options_.pose_graphs) {
    PoseGraphBenchOptions g;
    g.folder = std::filesystem::weakly_canonical(
                   std::filesystem::path(options_.odometry_folder).parent_path() / "pose_graphs")
                   .string();
    g.threads = options_.cpu_threads > 0 ? options_.cpu_threads : 2;
    g.quick = options_.quick;
    g.peers = options_.peers;
    g.graphs = options_.pose_graph_names;
    g.open3d_uncapped = options_.open3d_uncapped;
    pose_graph_ = RunPoseGraphBench(g);
  } else {
    Skip("pose graphs", "--no-pose-graphs");
  }
  if (options_.slam) {
    SlamBenchOptions s;
    const std::filesystem::path odometry = options_.odometry_folder;
    s.folders = {odometry.string(), (odometry.parent_path() / "tum_fr1_rpy_mid_15hz").string()};
    s.quick = options_.quick;
    slam_ = RunSlamBench(s);
  } else {
    Skip("SLAM", "--no-slam");
  }
  if (options_.tsdf) {
    TsdfBenchOptions t;
    t.folder = options_.odometry_folder;
    t.peers = options_.peers;
    t.quick = options_.quick;
    tsdf_ = RunTsdfBench(t);
  } else {
    Skip("TSDF", "--no-tsdf");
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
  meta_["busy"] = busy ? busy->ToJson() : json(nullptr);
  WriteJson();
  return 0;
}
}  // namespace bench
}  // namespace vkslam
