// vkslam-bench section: TSDF fusion against Open3D (tsdf_bench.h).
#include "tsdf_bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "bench_common.h"
#include "vkslam/engine/context.h"
#include "vkslam/host/geometry/mesh_raycaster.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/io/trajectory.h"
#include "vkslam/host/io/tum_dataset.h"
#include "vkslam/kernels/volume/tsdf_volume.h"
#ifdef VKSLAM_BENCH_HAVE_PEERS
#include "peers/peers_tsdf.h"
#endif

namespace vkslam {
namespace bench {
namespace {

using json = nlohmann::json;

double Ms(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

struct MeshDistance {
  double median_m = 0, mean_m = 0, found = 0;
};

// Every 10th vertex of `from` (with its normal) shot onto `onto` within 2 cm.
MeshDistance Distance(const std::vector<Eigen::Vector3f>& from,
                      const std::vector<Eigen::Vector3f>& from_normals, const TriangleMesh& onto) {
  PointCloud probes;
  for (size_t i = 0; i < from.size(); i += 10) {
    probes.points.push_back(from[i]);
    probes.normals.push_back(from_normals[i]);
  }
  probes.width = int(probes.points.size());
  MeshShootingOptions o;
  o.max_distance_m = 0.02f;
  const MeshCorrespondences hits =
      MeshRaycaster(onto).ShootNormals(probes, Eigen::Isometry3d::Identity(), o);
  std::vector<double> d;
  for (size_t i = 0; i < probes.size(); ++i) {
    if (hits.triangle_index[i] >= 0) d.push_back(std::abs(hits.distance_m[i]));
  }
  MeshDistance out;
  if (d.empty()) return out;
  std::sort(d.begin(), d.end());
  out.median_m = d[d.size() / 2];
  for (double x : d) out.mean_m += x / double(d.size());
  out.found = double(d.size()) / double(probes.size());
  return out;
}

}  // namespace

json RunTsdfBench(const TsdfBenchOptions& options) {
  json out = {{"backend", "cpu"}};
  std::printf(
      "\n== TSDF fusion (CPU backend; frames at their ground-truth poses; 1 cm voxels, "
      "4 cm truncation, depth up to 3 m)\n");
  std::vector<TumFrame> frames;
  Trajectory gt;
  std::vector<RgbImage> rgb;
  std::vector<DepthImageU16> depth;
  std::vector<Eigen::Isometry3d> poses;
  try {
    const std::string associations = options.folder + "/associations.txt";
    frames = ReadTumRgbdFolder(options.folder,
                               std::filesystem::exists(associations) ? associations : "");
    gt = ReadTumTrajectory(options.folder + "/groundtruth.txt");
    for (const TumFrame& f : frames) {
      Eigen::Isometry3d T;
      if (!InterpolatePose(gt, f.rgb_timestamp_s, 0.02, &T)) continue;
      rgb.push_back(ReadRgbPng(f.rgb_path));
      depth.push_back(ReadDepthPng(f.depth_path));
      poses.push_back(T);
      if (options.quick && poses.size() == 20) break;
    }
  } catch (const std::exception& e) {
    std::printf("SKIP tsdf %s: %s\n", options.folder.c_str(), e.what());
    return {{"skipped", e.what()}};
  }
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  ContextOptions context_options;
  context_options.quiet = true;
  Context context(Backend::kCpu, context_options);
  TsdfOptions o;
  o.voxel_size_m = 0.01f;
  o.truncation_m = 0.04f;
  o.max_depth_m = 3.0f;
  TsdfVolume volume(context, o);
  std::vector<double> integrate_ms;
  for (size_t i = 0; i < poses.size(); ++i) {
    const auto start = std::chrono::steady_clock::now();
    volume.Integrate(rgb[i], depth[i], k, poses[i]);
    integrate_ms.push_back(Ms(start));
  }
  auto start = std::chrono::steady_clock::now();
  const TsdfMesh mesh = volume.ExtractMesh();
  const double extract_ms = Ms(start);
  start = std::chrono::steady_clock::now();
  const TsdfRayCast cast = volume.RayCast(k, 640, 480, poses.front());
  const double raycast_ms = Ms(start);
  (void)cast;
  const double ours_integrate = Summarize(integrate_ms).median;
  std::printf("%-34s %6s %12s %11s %11s %10s %10s %12s\n", "implementation", "frames",
              "integrate ms", "extract ms", "raycast ms", "vertices", "triangles", "KiB / block");
  std::printf("%-34s %6zu %12.2f %11.1f %11.1f %10zu %10zu %12.1f\n", "vkslam TsdfVolume (cpu)",
              poses.size(), ours_integrate, extract_ms, raycast_ms, mesh.vertices.size(),
              mesh.triangles.size(),
              double(volume.memory_bytes()) / double(volume.blocks()) / 1024);
  out["folder"] = std::filesystem::path(options.folder).filename().string();
  out["frames"] = poses.size();
  out["vkslam"] = {{"integrate_ms_median", ours_integrate},
                   {"extract_ms", extract_ms},
                   {"raycast_ms_vga", raycast_ms},
                   {"vertices", mesh.vertices.size()},
                   {"triangles", mesh.triangles.size()},
                   {"blocks", volume.blocks()},
                   {"bytes_per_block", double(volume.memory_bytes()) / double(volume.blocks())}};
#ifdef VKSLAM_BENCH_HAVE_PEERS
  if (options.peers) {
    std::vector<PeerRgbdFrame> peer_frames;
    std::vector<PeerMatrix4> peer_poses;
    for (size_t i = 0; i < poses.size(); ++i) {
      PeerRgbdFrame p;
      p.width = rgb[i].width, p.height = rgb[i].height;
      p.rgb = reinterpret_cast<const uint8_t*>(rgb[i].data.data());
      p.depth = depth[i].data.data();
      p.depth_scale = 5000.f;
      p.fx = k.fx, p.fy = k.fy, p.cx = k.cx, p.cy = k.cy;
      peer_frames.push_back(p);
      PeerMatrix4 m{};
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) m[size_t(4 * r + c)] = poses[i].matrix()(r, c);
      peer_poses.push_back(m);
    }
    Open3dTsdfOptions po;
    const Open3dTsdfResult r = RunOpen3dScalableTsdf(peer_frames, peer_poses, po);
    const double theirs = Summarize(r.integrate_ms).median;
    std::printf("%-34s %6zu %12.2f %11.1f %11s %10zu %10zu %12s\n",
                ("Open3D ScalableTSDFVolume " + r.version).c_str(), poses.size(), theirs,
                r.extract_ms, "-", r.vertices.size(), r.triangles.size(), "-");
    TriangleMesh ours_mesh, their_mesh;
    ours_mesh.vertices.points = mesh.vertices;
    ours_mesh.vertices.width = int(mesh.vertices.size());
    ours_mesh.triangles = mesh.triangles;
    std::vector<Eigen::Vector3f> their_vertices, their_normals;
    for (const auto& v : r.vertices) their_vertices.push_back({v[0], v[1], v[2]});
    for (const auto& n : r.normals) their_normals.push_back({n[0], n[1], n[2]});
    their_mesh.vertices.points = their_vertices;
    their_mesh.vertices.width = int(their_vertices.size());
    their_mesh.triangles = r.triangles;
    const MeshDistance ours_to_theirs = Distance(mesh.vertices, mesh.normals, their_mesh);
    const MeshDistance theirs_to_ours = Distance(their_vertices, their_normals, ours_mesh);
    std::printf(
        "ratio ours / Open3D: integrate %.3f, extract %.3f; mesh distance ours -> Open3D "
        "median %.2f mm mean %.2f mm (found %.3f), Open3D -> ours median %.2f mm mean "
        "%.2f mm (found %.3f); Open3D threads %d\n",
        ours_integrate / theirs, extract_ms / r.extract_ms, 1e3 * ours_to_theirs.median_m,
        1e3 * ours_to_theirs.mean_m, ours_to_theirs.found, 1e3 * theirs_to_ours.median_m,
        1e3 * theirs_to_ours.mean_m, theirs_to_ours.found, r.threads);
    json settings = json::object();
    for (const auto& [key, value] : r.settings) settings[key] = value;
    out["open3d"] = {{"version", r.version},           {"settings", settings},
                     {"threads", r.threads},           {"integrate_ms_median", theirs},
                     {"extract_ms", r.extract_ms},     {"vertices", r.vertices.size()},
                     {"triangles", r.triangles.size()}};
    out["ratio_integrate"] = ours_integrate / theirs;
    out["ratio_extract"] = extract_ms / r.extract_ms;
    out["distance_ours_to_open3d"] = {{"median_m", ours_to_theirs.median_m},
                                      {"mean_m", ours_to_theirs.mean_m},
                                      {"found", ours_to_theirs.found}};
    out["distance_open3d_to_ours"] = {{"median_m", theirs_to_ours.median_m},
                                      {"mean_m", theirs_to_ours.mean_m},
                                      {"found", theirs_to_ours.found}};
  }
#endif
  return out;
}

}  // namespace bench
}  // namespace vkslam
