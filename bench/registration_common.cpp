// The registration sections' pairs and helpers (registration_common.h).
#include "registration_common.h"

#include <cmath>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/io/point_cloud_io.h"
#include "vkslam/host/io/trajectory.h"
#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/points/point_normals.h"
#include "vkslam/kernels/points/voxel_downsample.h"
#include "vkslam/kernels/search/correspondences.h"
#include "vkslam/kernels/search/spatial_grid.h"

namespace vkslam {
namespace bench {

double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

PoseError Compare(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  const Eigen::Isometry3d d = a.inverse() * b;
  return {Eigen::AngleAxisd(d.linear()).angle() * 180.0 / M_PI, d.translation().norm()};
}

Eigen::Isometry3d Perturbed(const Eigen::Isometry3d& T, double deg, const Eigen::Vector3d& t) {
  Eigen::Isometry3d P = Eigen::Isometry3d::Identity();
  P.linear() = Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d(1, 1, 0).normalized())
                   .toRotationMatrix();
  P.translation() = t;
  return P * T;
}

PointCloud Unproject(const DepthImageU16& depth, const PinholeIntrinsics& k, float scale) {
  std::vector<Eigen::Vector3f> points;
  for (int v = 0; v < depth.height; ++v) {
    for (int u = 0; u < depth.width; ++u) {
      const uint16_t d = depth.data[size_t(v) * size_t(depth.width) + size_t(u)];
      if (d == 0) continue;
      const float z = float(d) / scale;
      points.emplace_back((float(u) - k.cx) * z / k.fx, (float(v) - k.cy) * z / k.fy, z);
    }
  }
  return MakePointCloud(std::move(points));
}

NeighbourLists Neighbourhoods(Context& context, const PointCloud& cloud, int k, float radius_m) {
  const PointGrid grid(context, cloud, PointGridOptions{radius_m});
  KNearest knn = FindKNearest(context, grid, cloud.points, k, radius_m);
  NeighbourLists lists;
  lists.k = knn.k;
  lists.indices = std::move(knn.indices);
  return lists;
}

void AttachNormals(Context& cpu, PointCloud* cloud, int k, float radius_m, double* ms) {
  const auto start = Clock::now();
  cloud->normals =
      EstimatePointNormals(cpu, cloud->points, Neighbourhoods(cpu, *cloud, k, radius_m)).normals;
  *ms = MsSince(start);
}

Eigen::Isometry3d ReadMatrix(const std::string& path) {
  std::ifstream in(path);
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) in >> m(i / 4, i % 4);
  if (!in) throw Error(Error::Category::kIo, "cannot read 4x4 matrix '" + path + "'");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(Eigen::Matrix3d(m.topLeftCorner<3, 3>())).normalized()
                   .toRotationMatrix();
  T.translation() = m.topRightCorner<3, 1>();
  return T;
}

BenchPair RawTumPair(const std::string& data) {
  BenchPair p;
  p.name = "tum-fr1xyz-1cm";
  const std::string dir = data + "/tum_fr1_xyz/";
  const double t_target = 1305031102.160407, t_source = 1305031102.262886;
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  p.target = Unproject(ReadDepthPng(dir + "depth/1305031102.160407.png"), k, 5000.f);
  p.source = Unproject(ReadDepthPng(dir + "depth/1305031102.262886.png"), k, 5000.f);
  const Trajectory gt = ReadTumTrajectory(dir + "groundtruth.txt");
  Eigen::Isometry3d T_wt, T_ws;
  if (!InterpolatePose(gt, t_target, 0.05, &T_wt) || !InterpolatePose(gt, t_source, 0.05, &T_ws)) {
    throw Error(Error::Category::kInvalidArgument, "TUM pair: no ground truth at the depth stamps");
  }
  p.T_truth = T_wt.inverse() * T_ws;
  p.truth = "TUM mocap ground truth at the depth timestamps";
  p.max_distance_m = 0.05f;
  p.voxel_size_m = 0.01f;
  p.normal_radius_m = 0.03f;
  return p;
}

BenchPair RawBunnyPair(const std::string& data) {
  BenchPair p;
  p.name = "bunny-045-000";
  const std::string dir = data + "/stanford_bunny/";
  p.target = ReadPointCloud(dir + "bun000.ply");
  p.source = ReadPointCloud(dir + "bun045.ply");
  p.T_truth = ReadMatrix(dir + "bun045_to_bun000_truth.txt");
  p.T_init = Perturbed(p.T_truth, 10.0, Eigen::Vector3d(0.02, 0, 0));
  p.truth = "bun.conf poses; start: truth perturbed by 10 deg and 2 cm";
  p.max_distance_m = 0.02f;
  p.max_iterations = 50;
  p.voxel_size_m = 0.f;
  p.normal_radius_m = 0.003f;
  return p;
}

BenchPair RawVelodynePair(const std::string& data) {
  BenchPair p;
  p.name = "velodyne-0.25m";
  const std::string dir = data + "/velodyne_pair/";
  p.target = ReadPointCloud(dir + "251370668.pcd");
  p.source = ReadPointCloud(dir + "251371071.pcd");
  p.target.intensities.clear();
  p.source.intensities.clear();
  p.T_truth = ReadMatrix(dir + "relative.txt");
  p.truth = "fast_gicp's reference (a registration result)";
  p.max_distance_m = 1.0f;
  p.voxel_size_m = 0.25f;
  p.normal_radius_m = 1.0f;
  return p;
}

BenchPair Prepared(Context& cpu, BenchPair p) {
  if (p.voxel_size_m > 0.f) {
    p.target = VoxelDownsample(cpu, p.target, p.voxel_size_m);
    p.source = VoxelDownsample(cpu, p.source, p.voxel_size_m);
  }
  AttachNormals(cpu, &p.target, kPairNormalNeighbours, p.normal_radius_m, &p.normals_ms);
  return p;
}

BenchPair TumPair(Context& cpu, const std::string& data) {
  return Prepared(cpu, RawTumPair(data));
}
BenchPair BunnyPair(Context& cpu, const std::string& data) {
  return Prepared(cpu, RawBunnyPair(data));
}
BenchPair VelodynePair(Context& cpu, const std::string& data) {
  return Prepared(cpu, RawVelodynePair(data));
}

std::unique_ptr<Context> RegistrationContext(Backend backend, int cpu_threads) {
  ContextOptions options;
  options.quiet = true;
  options.cpu_threads = cpu_threads;
  return std::make_unique<Context>(backend, options);
}

RegistrationOptions PairOptions(const BenchPair& p, RegistrationMethod method, float voxel_size_m,
                                DeviceNearestStructure device_nearest) {
  RegistrationOptions o;
  o.method = method;
  o.scales = {{voxel_size_m, p.max_distance_m, p.max_iterations}};
  o.device_nearest = device_nearest;
  return o;
}

#ifdef VKSLAM_BENCH_HAVE_PEERS
std::vector<float> Flat(const std::vector<Eigen::Vector3f>& v) {
  std::vector<float> out;
  out.reserve(3 * v.size());
  for (const auto& p : v) out.insert(out.end(), {p.x(), p.y(), p.z()});
  return out;
}

#endif

}  // namespace bench
}  // namespace vkslam
