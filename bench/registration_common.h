// What the registration sections of vkslam-bench share (registration_bench.h): the bundled
// pairs, pose errors, the contexts the rows run on, and the sections other than the main
// registration table (nearest neighbours, stage times).
#pragma once

#include <Eigen/Geometry>
#include <chrono>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "vkslam/engine/context.h"
#include "vkslam/host/registration/icp_registration.h"
#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/core/image.h"
#include "vkslam/kernels/core/point_cloud.h"
#include "vkslam/kernels/points/point_normals.h"
#ifdef VKSLAM_BENCH_HAVE_PEERS
#include "peers/peers_registration.h"
#endif

namespace vkslam {
namespace bench {

using Clock = std::chrono::steady_clock;

// Milliseconds from t to now.
double MsSince(Clock::time_point t);

struct BenchPair {
  std::string name;
  PointCloud source, target;  // target with normals (vkslam's k-NN PCA)
  Eigen::Isometry3d T_init = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_truth = Eigen::Isometry3d::Identity();
  std::string truth;  // where T_truth comes from
  float max_distance_m = 0.05f;
  int max_iterations = 30;
  double normals_ms = 0;  // vkslam's normal estimation on the target, CPU backend
  // How the raw clouds become the pair's: voxel centroids (0: kept as read), then target
  // normals from kPairNormalNeighbours neighbours within normal_radius_m.
  float voxel_size_m = 0.f;
  float normal_radius_m = 0.f;
};
constexpr int kPairNormalNeighbours = 20;

struct PoseError {
  double rotation_deg = 0, translation_m = 0;
};
// Angle and translation of a^-1 b.
PoseError Compare(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);
// (deg about (1, 1, 0), then t) applied on the left of T.
Eigen::Isometry3d Perturbed(const Eigen::Isometry3d& T, double deg, const Eigen::Vector3d& t);
// Every pixel with depth, in the camera frame (m); `scale` depth units per metre.
PointCloud Unproject(const DepthImageU16& depth, const PinholeIntrinsics& k, float scale);
// The k nearest of each point of `cloud` among its own points within radius_m (a PointGrid
// with cells of radius_m, then FindKNearest).
NeighbourLists Neighbourhoods(Context& context, const PointCloud& cloud, int k, float radius_m);
// k-NN PCA normals within radius_m onto `cloud`; *ms: the time it took.
void AttachNormals(Context& cpu, PointCloud* cloud, int k, float radius_m, double* ms);
// A 4x4 row-major text matrix as a rigid transform (rotation re-orthonormalised).
Eigen::Isometry3d ReadMatrix(const std::string& path);

// The bundled pairs under `data` (tests/data) as read (raw clouds, no normals; intensities
// dropped), with the voxel size and normal radius their prepared form uses.
BenchPair RawTumPair(const std::string& data);
BenchPair RawBunnyPair(const std::string& data);
BenchPair RawVelodynePair(const std::string& data);
// The raw pair voxelised and given target normals on `cpu` (normals_ms: their time).
BenchPair Prepared(Context& cpu, BenchPair raw);
// Raw*Pair, Prepared: the pairs of the registration rows (registration_bench.h).
BenchPair TumPair(Context& cpu, const std::string& data);
BenchPair BunnyPair(Context& cpu, const std::string& data);
BenchPair VelodynePair(Context& cpu, const std::string& data);

// The contexts of the registration rows: quiet, `cpu_threads` (0: the backend's default).
// Throws like Context.
std::unique_ptr<Context> RegistrationContext(Backend backend, int cpu_threads);

// The options of a vkslam registration row: `method`, one scale (voxel_size_m, the pair's
// max distance and iteration cap) and, on Vulkan, what ICP's nearest search walks. The one
// place the bench sets RegistrationOptions::device_nearest.
RegistrationOptions PairOptions(const BenchPair& p, RegistrationMethod method, float voxel_size_m,
                                DeviceNearestStructure device_nearest);

// nearest_bench.cpp: one-nearest queries of p's source into its target within
// p.max_distance_m on every context in `ours` (named by `names`), and the peers when built in.
nlohmann::json NearestNeighbourSection(const BenchPair& p,
                                       const std::vector<std::unique_ptr<Context>>& ours,
                                       const std::vector<std::string>& names, int runs);

// registration_stages_bench.cpp: raw clouds to pose by stage (downsample, normals or
// covariances, search structure, iterations) and one whole Register() call, for each pair on
// each context; see the function's comment.
nlohmann::json RegistrationStages(const std::vector<BenchPair>& raw_pairs,
                                  const std::vector<std::unique_ptr<Context>>& contexts,
                                  const std::vector<std::string>& names, int runs,
                                  DeviceNearestStructure device_nearest);

#ifdef VKSLAM_BENCH_HAVE_PEERS
std::vector<float> Flat(const std::vector<Eigen::Vector3f>& v);
#endif

}  // namespace bench
}  // namespace vkslam
