// `vkslam fuse <tum-folder> --trajectory traj.txt --mesh out.ply`: TSDF fusion
// (kernels/volume/tsdf_volume.h) of a TUM RGB-D folder at the poses of a TUM trajectory (the
// ground truth, or what `vkslam odometry` / `vkslam slam` wrote), the mesh written as binary
// PLY with colours and normals, and a PNG picture beside the mesh (the volume ray cast from the
// first fused pose, 0.5 m behind it, shaded by the surface normals).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "cli_checks.h"
#include "commands.h"
#include "trajectory_report.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/io/ply_io.h"
#include "vkslam/host/io/tum_dataset.h"
#include "vkslam/kernels/volume/tsdf_volume.h"

namespace vkslam {
namespace tools {
namespace {

double MsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

// The volume ray cast from `T_world_camera`, each pixel coloured by its surface normal (camera
// frame, x -> red, y -> green, z -> blue, facing the camera), black where nothing is hit.
RgbImage NormalPicture(const TsdfVolume& volume, const Eigen::Isometry3d& T_world_camera,
                       const PinholeIntrinsics& k, int width, int height) {
  const TsdfRayCast cast = volume.RayCast(k, width, height, T_world_camera);
  RgbImage picture(width, height);
  for (size_t i = 0; i < picture.data.size(); ++i) {
    const Eigen::Vector3f& n = cast.normals[i];
    if (cast.depth_m[i] <= 0.f || n.isZero()) continue;
    auto channel = [](float x) { return uint8_t(std::lround(255.f * (0.5f - 0.5f * x))); };
    picture.data[i] = {channel(n.x()), channel(n.y()), channel(n.z())};
  }
  return picture;
}

}  // namespace

int RunFuseCommand(const FuseArgs& args) {
  RequireFlag(std::isfinite(args.voxel) && args.voxel > 0.f, "--voxel", args.voxel,
              "must be finite and > 0 (metres)");
  RequireFlag(std::isfinite(args.truncation) && args.truncation >= args.voxel, "--trunc",
              args.truncation, "must be finite and at least --voxel (metres)");
  RequireFlag(std::isfinite(args.max_depth) && args.max_depth > 0.f, "--max-depth", args.max_depth,
              "must be finite and > 0 (metres)");
  RequireFlag(args.max_frames >= 0, "--max-frames", args.max_frames, "must be >= 0 (0: all)");
  RequireFlag(args.every >= 1, "--every", args.every, "must be >= 1");
  RequireFlag(std::isfinite(args.depth_scale) && args.depth_scale > 0.f, "--depth-scale",
              args.depth_scale, "must be finite and > 0 (depth units per metre)");
  const PinholeIntrinsics k = ParseIntrinsicsFlag(args.intrinsics, TumFreiburg1Intrinsics());
  const std::vector<TumFrame> frames = ReadTumRgbdFolder(args.folder, args.associations_path);
  if (frames.empty()) {
    throw Error(Error::Category::kInvalidArgument, "no associated frames in '" + args.folder + "'");
  }
  const Trajectory trajectory = ReadTumTrajectory(args.trajectory_path);
  std::string picture_path = args.picture_path;
  if (picture_path.empty()) {
    picture_path = std::filesystem::path(args.mesh_path).replace_extension(".png").string();
  }
  std::vector<std::string> inputs = TumFolderInputs(args.folder, args.associations_path, frames);
  inputs.push_back(args.trajectory_path);
  OutputFiles outputs(inputs);
  outputs.Add(args.mesh_path, "--mesh");
  outputs.Add(picture_path, "--picture");

  // TSDF fusion has only its CPU backend so far: auto (and VKSLAM_BACKEND) take the CPU;
  // --backend vulkan is refused by TsdfVolume, saying so.
  const Backend requested = ParseEnum<Backend>(args.backend);
  Context context(requested == Backend::kAuto ? Backend::kCpu : requested);
  TsdfOptions options;
  options.voxel_size_m = args.voxel;
  options.truncation_m = args.truncation;
  options.max_depth_m = args.max_depth;
  options.depth_scale = args.depth_scale;
  options.max_blocks = args.max_blocks;
  TsdfVolume volume(context, options);
  std::fprintf(stderr, "vkslam fuse: %s, voxel %.4f m, truncation %.4f m, on %s\n",
               args.folder.c_str(), args.voxel, args.truncation, context.device_name().c_str());
  const bool tty = isatty(fileno(stderr)) != 0;
  const size_t last =
      args.max_frames > 0 ? std::min(frames.size(), size_t(args.max_frames)) : frames.size();
  int fused = 0, without_pose = 0;
  std::vector<double> integrate_ms;
  Eigen::Isometry3d first_pose = Eigen::Isometry3d::Identity();
  int width = 640, height = 480;
  const auto start = std::chrono::steady_clock::now();
  for (size_t i = 0; i < last; i += size_t(args.every)) {
    Eigen::Isometry3d T_world_camera;
    if (!InterpolatePose(trajectory, frames[i].rgb_timestamp_s, 0.02, &T_world_camera)) {
      ++without_pose;
      continue;
    }
    try {
      const RgbImage rgb = ReadRgbPng(frames[i].rgb_path);
      const DepthImageU16 depth = ReadDepthPng(frames[i].depth_path);
      const auto t0 = std::chrono::steady_clock::now();
      volume.Integrate(rgb, depth, k, T_world_camera);
      integrate_ms.push_back(MsSince(t0));
      if (fused == 0) first_pose = T_world_camera, width = rgb.width, height = rgb.height;
    } catch (const Error& e) {
      throw Error(e.category(), "frame " + std::to_string(i) + " (colour '" + frames[i].rgb_path +
                                    "', t = " + std::to_string(frames[i].rgb_timestamp_s) +
                                    "): " + e.what());
    }
    ++fused;
    if (tty || fused % 20 == 0 || i + size_t(args.every) >= last) {
      std::fprintf(stderr, "%s[%4zu/%zu] fused %d  blocks %lld (%.0f MiB)%s", tty ? "\r" : "",
                   i + 1, last, fused, (long long)volume.blocks(),
                   volume.memory_bytes() / 1048576.0, tty ? "" : "\n");
    }
  }
  if (tty) std::fprintf(stderr, "\n");
  if (fused == 0) {
    throw Error(Error::Category::kInvalidArgument,
                "no frame of '" + args.folder + "' has a pose in --trajectory '" +
                    args.trajectory_path + "' within 0.02 s of its colour timestamp");
  }
  const auto extract_start = std::chrono::steady_clock::now();
  const TsdfMesh mesh = volume.ExtractMesh();
  const double extract_ms = MsSince(extract_start);
  TriangleMesh out;
  out.vertices.points = mesh.vertices;
  out.vertices.normals = mesh.normals;
  out.vertices.colours = mesh.colours;
  out.vertices.width = int(mesh.vertices.size());
  out.triangles = mesh.triangles;
  WritePlyMesh(args.mesh_path, out);
  const Eigen::Isometry3d behind = first_pose * Eigen::Translation3d(0.0, 0.0, -0.5);
  WriteRgbPng(picture_path, NormalPicture(volume, behind, k, width, height));
  std::sort(integrate_ms.begin(), integrate_ms.end());
  std::printf(
      "frames fused %d  without a pose %d  blocks %lld (%.1f MiB)  vertices %zu  "
      "triangles %zu\n",
      fused, without_pose, (long long)volume.blocks(), volume.memory_bytes() / 1048576.0,
      mesh.vertices.size(), mesh.triangles.size());
  std::printf("integrate median %.2f ms per frame  extract %.1f ms  wall %.2f s\n",
              integrate_ms[integrate_ms.size() / 2], extract_ms, MsSince(start) / 1e3);
  std::printf("wrote %s and %s\n", args.mesh_path.c_str(), picture_path.c_str());
  outputs.Commit();
  return 0;
}

}  // namespace tools
}  // namespace vkslam
