// Open3D peer: legacy pipelines::odometry::ComputeRGBDOdometry, frame to frame. Built without
// -march=native into vkslam_bench_open3d (see peers.h, peers_odometry.h).
#include <open3d/Open3DConfig.h>
#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/pipelines/odometry/Odometry.h>
#include <open3d/pipelines/odometry/OdometryOption.h>
#include <open3d/pipelines/odometry/RGBDOdometryJacobian.h>
#include <open3d/utility/Parallel.h>

#include <chrono>
#include <cstring>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <tuple>

#include "peer_matrix.h"
#include "peers_common.h"
#include "peers_odometry.h"

namespace vkslam {
namespace bench {
namespace {

using peers::Clock;
using peers::Ms;
using peers::ToRowMajor;

// The copy into Open3D's own images counts as decoding (untimed): a caller of Open3D would
// have decoded straight into them.
struct Open3dFrame {
  open3d::geometry::Image color;
  open3d::geometry::Image depth;
};

Open3dFrame ToOpen3d(const PeerRgbdFrame& f) {
  if (f.width <= 0 || f.height <= 0 || f.rgb == nullptr || f.depth == nullptr) {
    throw std::invalid_argument("PeerRgbdFrame: empty size or null rgb/depth");
  }
  const size_t n = size_t(f.width) * size_t(f.height);
  Open3dFrame out;
  out.color.Prepare(f.width, f.height, 3, 1);
  std::memcpy(out.color.data_.data(), f.rgb, 3 * n);
  out.depth.Prepare(f.width, f.height, 1, 2);
  std::memcpy(out.depth.data_.data(), f.depth, n * sizeof(uint16_t));
  return out;
}

std::shared_ptr<open3d::geometry::RGBDImage> MakeRgbd(const Open3dFrame& f, double depth_scale,
                                                      const Open3dOdometryOptions& o) {
  return open3d::geometry::RGBDImage::CreateFromColorAndDepth(f.color, f.depth, depth_scale,
                                                              o.depth_trunc_m,
                                                              /*convert_rgb_to_intensity=*/true);
}

open3d::pipelines::odometry::OdometryOption MakeOption(const Open3dOdometryOptions& o) {
  return open3d::pipelines::odometry::OdometryOption(o.iterations_per_level, o.depth_diff_max_m,
                                                     o.depth_min_m, o.depth_max_m);
}

open3d::camera::PinholeCameraIntrinsic MakeIntrinsic(const PeerRgbdFrame& f) {
  return open3d::camera::PinholeCameraIntrinsic(f.width, f.height, f.fx, f.fy, f.cx, f.cy);
}

void CheckSameCamera(const PeerRgbdFrame& a, const PeerRgbdFrame& b) {
  if (a.width != b.width || a.height != b.height || a.depth_scale != b.depth_scale ||
      a.fx != b.fx || a.fy != b.fy || a.cx != b.cx || a.cy != b.cy) {
    throw std::invalid_argument("Open3D odometry peer: frames differ in size, depth_scale or "
                                "intrinsics");
  }
}

// Read back from the option object actually passed, not from our request.
std::vector<std::pair<std::string, std::string>> Settings(
    const Open3dOdometryOptions& o, const open3d::pipelines::odometry::OdometryOption& opt,
    const PeerRgbdFrame& f) {
  std::ostringstream levels;
  for (size_t i = 0; i < opt.iteration_number_per_pyramid_level_.size(); ++i) {
    levels << (i ? "," : "") << opt.iteration_number_per_pyramid_level_[i];
  }
  const bool color = o.term == Open3dOdometryTerm::kColor;
  return {
      {"call", "pipelines::odometry::ComputeRGBDOdometry (legacy)"},
      {"jacobian", color ? "RGBDOdometryJacobianFromColorTerm"
                         : "RGBDOdometryJacobianFromHybridTerm"},
      {"iteration_number_per_pyramid_level", "{" + levels.str() + "} (coarsest first)"},
      {"depth_diff_max", std::to_string(opt.depth_diff_max_)},
      {"depth_min", std::to_string(opt.depth_min_)},
      {"depth_max", std::to_string(opt.depth_max_)},
      {"rgbd", "RGBDImage::CreateFromColorAndDepth(depth_scale " +
                   std::to_string(f.depth_scale) + ", depth_trunc " +
                   std::to_string(o.depth_trunc_m) + ", convert_rgb_to_intensity true)"},
      {"intrinsic", "PinholeCameraIntrinsic(" + std::to_string(f.width) + ", " +
                        std::to_string(f.height) + ", " + std::to_string(f.fx) + ", " +
                        std::to_string(f.fy) + ", " + std::to_string(f.cx) + ", " +
                        std::to_string(f.cy) + "), no distortion"},
      {"odo_init", "identity for every pair"},
      {"on_failure", o.on_failure == OdometryFailurePolicy::kIdentity
                         ? "identity (no motion)"
                         : "previous successful relative motion"},
      {"threads", std::to_string(open3d::utility::EstimateMaxThreads()) +
                      " (utility::EstimateMaxThreads, OpenMP)"},
  };
}

std::tuple<bool, Eigen::Matrix4d> Odometry(const open3d::geometry::RGBDImage& source,
                                           const open3d::geometry::RGBDImage& target,
                                           const open3d::camera::PinholeCameraIntrinsic& k,
                                           const Open3dOdometryOptions& o,
                                           const open3d::pipelines::odometry::OdometryOption& opt) {
  namespace odo = open3d::pipelines::odometry;
  const Eigen::Matrix4d init = Eigen::Matrix4d::Identity();
  bool ok = false;
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  Eigen::Matrix6d info;
  if (o.term == Open3dOdometryTerm::kColor) {
    std::tie(ok, T, info) =
        odo::ComputeRGBDOdometry(source, target, k, init, odo::RGBDOdometryJacobianFromColorTerm(),
                                 opt);
  } else {
    std::tie(ok, T, info) = odo::ComputeRGBDOdometry(
        source, target, k, init, odo::RGBDOdometryJacobianFromHybridTerm(), opt);
  }
  return {ok, T};
}

}  // namespace

OdometrySequenceResult RunOpen3dRgbdOdometrySequence(const std::vector<PeerRgbdFrame>& frames,
                                                     const Open3dOdometryOptions& options) {
  if (frames.empty()) throw std::invalid_argument("Open3D odometry peer: no frames");
  for (const PeerRgbdFrame& f : frames) CheckSameCamera(frames[0], f);

  OdometrySequenceResult result;
  result.version = "Open3D " OPEN3D_VERSION;
  result.threads = open3d::utility::EstimateMaxThreads();
  const open3d::pipelines::odometry::OdometryOption opt = MakeOption(options);
  const open3d::camera::PinholeCameraIntrinsic k = MakeIntrinsic(frames[0]);
  result.settings = Settings(options, opt, frames[0]);
  result.settings.emplace_back(
      "timed", "per pair: CreateFromColorAndDepth of the new frame + ComputeRGBDOdometry "
               "(frame 0's creation in first_frame_ms; copy into open3d Images untimed)");
  const double depth_scale = frames[0].depth_scale;

  Eigen::Matrix4d T_world = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d last_good = Eigen::Matrix4d::Identity();
  result.T_world_camera.push_back(ToRowMajor(T_world));
  result.timestamps_s.push_back(frames[0].timestamp_s);

  Open3dFrame target_frame = ToOpen3d(frames[0]);
  Clock::time_point start = Clock::now();
  std::shared_ptr<open3d::geometry::RGBDImage> target = MakeRgbd(target_frame, depth_scale,
                                                                 options);
  result.first_frame_ms = Ms(start, Clock::now());

  for (size_t i = 0; i + 1 < frames.size(); ++i) {
    const Open3dFrame source_frame = ToOpen3d(frames[i + 1]);
    start = Clock::now();
    std::shared_ptr<open3d::geometry::RGBDImage> source = MakeRgbd(source_frame, depth_scale,
                                                                   options);
    bool ok = false;
    Eigen::Matrix4d T;
    std::tie(ok, T) = Odometry(*source, *target, k, options, opt);
    result.wall_ms.push_back(Ms(start, Clock::now()));

    if (ok) {
      last_good = T;
    } else {
      ++result.failures;
      T = options.on_failure == OdometryFailurePolicy::kIdentity ? Eigen::Matrix4d::Identity()
                                                                 : last_good;
    }
    T_world = T_world * T;
    result.success.push_back(ok ? 1 : 0);
    result.T_i_next.push_back(ToRowMajor(T));
    result.T_world_camera.push_back(ToRowMajor(T_world));
    result.timestamps_s.push_back(frames[i + 1].timestamp_s);
    target = std::move(source);
  }
  return result;
}

OdometryPairResult RunOpen3dRgbdOdometryPair(const PeerRgbdFrame& target,
                                             const PeerRgbdFrame& source,
                                             const Open3dOdometryOptions& options, int warmup,
                                             int runs) {
  CheckSameCamera(target, source);
  OdometryPairResult result;
  result.version = "Open3D " OPEN3D_VERSION;
  result.threads = open3d::utility::EstimateMaxThreads();
  result.warmup = warmup;
  const open3d::pipelines::odometry::OdometryOption opt = MakeOption(options);
  const open3d::camera::PinholeCameraIntrinsic k = MakeIntrinsic(target);
  result.settings = Settings(options, opt, target);
  result.settings.emplace_back("timed", "CreateFromColorAndDepth of both frames + "
                                        "ComputeRGBDOdometry (copy into open3d Images untimed)");

  const Open3dFrame t = ToOpen3d(target);
  const Open3dFrame s = ToOpen3d(source);
  for (int i = 0; i < warmup + runs; ++i) {
    const Clock::time_point start = Clock::now();
    const auto target_rgbd = MakeRgbd(t, target.depth_scale, options);
    const auto source_rgbd = MakeRgbd(s, source.depth_scale, options);
    bool ok = false;
    Eigen::Matrix4d T;
    std::tie(ok, T) = Odometry(*source_rgbd, *target_rgbd, k, options, opt);
    const Clock::time_point stop = Clock::now();
    if (i >= warmup) result.wall_ms.push_back(Ms(start, stop));
    result.success = ok;
    result.T_target_source = ToRowMajor(T);
  }
  return result;
}

}  // namespace bench
}  // namespace vkslam
