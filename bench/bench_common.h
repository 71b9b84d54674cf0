// Shared pieces of vkslam-bench: run statistics, one measurement record, the depth frames the
// kernels run on, and the printed table.
//
// Units: times in milliseconds (wall = std::chrono::steady_clock around one complete call;
// device = Vulkan timestamp span of the call's last submit), bytes per call, GB = 1e9 bytes.
#pragma once

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/core/image.h"
#ifdef VKSLAM_BENCH_HAVE_PEERS
#include "peers/peers_odometry.h"  // PeerMatrix4
#endif

namespace vkslam {
namespace bench {

struct Summary {
  double median = 0;
  double min = 0;
  double max = 0;
  int count = 0;  // 0: no values (median/min/max are then meaningless)
};

// Median (mean of the two middle values for an even count), min and max.
Summary Summarize(std::vector<double> values);
// Linear-interpolated percentile, p in [0, 100]; NaN for an empty input.
double Percentile(std::vector<double> values, double p);

// One measured implementation of one kernel at one size.
struct Record {
  std::string kernel;  // "normals-cross", "normals-pca5", "pyramid-3l", "memcpy", "triad", ...
  std::string impl;    // "vkslam-cpu", "vkslam-cpu-1t", "vkslam-vulkan", "pcl-ii-covariance", ...
  std::string device;  // device name as the implementation reports it
  int threads = 0;     // CPU threads the implementation runs on (lavapipe: its worker threads)
  int width = 0;
  int height = 0;
  int warmup = 0;                  // untimed calls made before the timed ones
  std::vector<double> wall_ms;     // one entry per timed call
  std::vector<double> device_ms;   // Vulkan timestamps per timed call; empty when unavailable
  // Normals only: the same call through the overload that refills a caller-owned NormalMap
  // (no allocation after the first call). Empty where not measured.
  std::vector<double> reuse_wall_ms;
  std::vector<double> reuse_device_ms;
  double bytes_moved = 0;          // per call; 0 when not counted
  std::string bytes_formula;       // how bytes_moved was counted
  double bandwidth_limit_gb_per_s = 0;  // machine limit for `threads`; 0 when not applicable
  nlohmann::json settings = nlohmann::json::object();  // parameters the call ran with
  std::string note;

  // bytes_moved / median wall time, in GB/s; 0 when bytes_moved is 0.
  double GbPerS() const;
  // GbPerS() / bandwidth_limit_gb_per_s; 0 when either is 0.
  double RatioToBandwidth() const;
  nlohmann::json ToJson() const;
};

// A depth frame and the intrinsics that belong to its pixel grid.
struct DepthFrame {
  DepthImageU16 depth;
  PinholeIntrinsics intrinsics;
  float depth_scale = 5000.f;  // sensor units per metre
  std::string source;          // where it came from (path, and "resampled from WxH")
};

// Nearest-neighbour resampling to width x height: target pixel (u, v) takes source pixel
// (floor((u + 0.5) * w / W), floor((v + 0.5) * h / H)). Intrinsics follow the same pixel-centre
// convention as PinholeIntrinsics::AtLevel: f' = f * W / w, c' = (c + 0.5) * W / w - 0.5.
DepthFrame ResampleNearest(const DepthFrame& frame, int width, int height);

// Depth in metres (value / depth_scale; 0 stays 0 = invalid).
DepthImageF32 ToMetres(const DepthImageU16& depth, float depth_scale);

// Prints the records as an aligned table to stdout.
void PrintTable(const std::vector<Record>& records);

// Formats like printf into a std::string.
std::string Format(const char* format, ...) __attribute__((format(printf, 1, 2)));

#ifdef VKSLAM_BENCH_HAVE_PEERS
// A peer's row-major 4x4 and back. FromPeer re-orthonormalises the rotation: Open3D's chained
// products drift off SO(3) by rounding, and the evaluations assume a rotation.
PeerMatrix4 ToPeer(const Eigen::Isometry3d& T);
Eigen::Isometry3d FromPeer(const PeerMatrix4& m);
#endif

}  // namespace bench
}  // namespace vkslam
