// Peer RGB-D odometry: Open3D's legacy open3d::pipelines::odometry::ComputeRGBDOdometry, run
// frame to frame over a sequence, or on one pair repeatedly for timing.
//
// Plain C++ on purpose, as peers.h: no Eigen or Open3D type crosses this header, and the
// implementation (peers_open3d_odometry.cpp, in vkslam_bench_open3d) never sees vkslam's headers
// and is built without -march=native.
//
// Conventions (checked against Open3D 0.16's source and on TUM fr1/xyz against ground truth):
// - ComputeRGBDOdometry(source, target) returns T with p_target = T p_source (its correspondence
//   search back-projects each source pixel, applies T, and projects into the target). Here the
//   source is the later frame i+1 and the target frame i, so T = T_i_(i+1) and
//   T_world_(i+1) = T_world_i T_i_(i+1).
// - Colour: RGBDImage::CreateFromColorAndDepth(convert_rgb_to_intensity = true) turns 8-bit RGB
//   into float I = (0.299 R + 0.587 G + 0.114 B) / 255; odometry then rescales both images so
//   their mean over the initial correspondences is 0.5, so the absolute scale does not matter.
// - Depth: CreateFromColorAndDepth gives float metres = value / depth_scale, and sets values
//   >= depth_trunc to 0; odometry then marks depth <= 0, < depth_min or > depth_max as invalid
//   (NaN) and smooths depth and intensity with a 3x3 Gaussian before building its pyramid.
// Matrices are 4x4, row-major, 16 doubles.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace vkslam {
namespace bench {

using PeerMatrix4 = std::array<double, 16>;  // row-major: element (r, c) at [4 * r + c]

// One registered RGB-D frame; the pointers must stay valid during the call.
struct PeerRgbdFrame {
  int width = 0;
  int height = 0;
  const uint8_t* rgb = nullptr;     // width * height * 3 bytes, R G B, row-major
  const uint16_t* depth = nullptr;  // width * height, row-major, 0 = no measurement
  float depth_scale = 5000.f;       // sensor units per metre (TUM: 5000)
  float fx = 0.f, fy = 0.f, cx = 0.f, cy = 0.f;
  double timestamp_s = 0.0;  // copied into the result (TUM: the colour timestamp)
};

enum class Open3dOdometryTerm {
  kColor,   // RGBDOdometryJacobianFromColorTerm (photometric only)
  kHybrid,  // RGBDOdometryJacobianFromHybridTerm (photometric + depth), Open3D's default
};

// What the chain uses for a pair that Open3D reports as failed (Open3D then returns identity).
enum class OdometryFailurePolicy {
  kIdentity,          // assume no motion over the pair
  kPreviousRelative,  // repeat the last successful pair's motion (constant velocity)
};

// Defaults are Open3D's OdometryOption defaults; depth_trunc_m matches its CreateFromTUMFormat.
struct Open3dOdometryOptions {
  Open3dOdometryTerm term = Open3dOdometryTerm::kColor;
  std::vector<int> iterations_per_level = {20, 10, 5};  // coarsest level first
  double depth_diff_max_m = 0.03;
  double depth_min_m = 0.0;
  double depth_max_m = 4.0;
  double depth_trunc_m = 4.0;  // CreateFromColorAndDepth: depth >= this becomes 0
  OdometryFailurePolicy on_failure = OdometryFailurePolicy::kIdentity;
};

struct OdometrySequenceResult {
  // Per pair (i, i+1), i = 0 .. frames-2:
  std::vector<double> wall_ms;        // RGBDImage creation for frame i+1 + ComputeRGBDOdometry
  std::vector<uint8_t> success;       // Open3D's is_success
  std::vector<PeerMatrix4> T_i_next;  // used in the chain: p_i = T p_(i+1) (see on_failure)
  // Per frame: T_world_camera with frame 0 = identity, and the frame's timestamp.
  std::vector<PeerMatrix4> T_world_camera;
  std::vector<double> timestamps_s;
  double first_frame_ms = 0.0;  // RGBDImage creation for frame 0 (not in any pair)
  int failures = 0;
  int threads = 1;
  std::string version;
  std::vector<std::pair<std::string, std::string>> settings;  // what was set on Open3D
};

// Frame-to-frame odometry over `frames` (all of one size and one camera: frame 0's intrinsics
// are used). Every pair starts from identity (Open3D's default odo_init). Each frame's
// RGBDImage is built once and reused as the next pair's target, as a tracker would.
// Throws std::invalid_argument on empty or mismatched frames.
OdometrySequenceResult RunOpen3dRgbdOdometrySequence(const std::vector<PeerRgbdFrame>& frames,
                                                     const Open3dOdometryOptions& options);

struct OdometryPairResult {
  std::vector<double> wall_ms;  // per timed run: both RGBDImage creations + ComputeRGBDOdometry
  int warmup = 0;
  bool success = false;       // of the last run
  PeerMatrix4 T_target_source{};  // of the last run: p_target = T p_source
  int threads = 1;
  std::string version;
  std::vector<std::pair<std::string, std::string>> settings;
};

// One pair, warmup + runs times, starting from identity each time. For frames i (target) and
// i+1 (source) this gives T_i_(i+1) as in the sequence.
OdometryPairResult RunOpen3dRgbdOdometryPair(const PeerRgbdFrame& target,
                                             const PeerRgbdFrame& source,
                                             const Open3dOdometryOptions& options, int warmup,
                                             int runs);

}  // namespace bench
}  // namespace vkslam
