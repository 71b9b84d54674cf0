// Peer point-cloud registration (PCL, Open3D) on the same clouds as vkslam's ICP: one-nearest-
// neighbour query throughput and element-wise results, and whole ICP / GICP registrations.
//
// Plain C++ on purpose, as peers.h: no Eigen, PCL or Open3D type crosses this header. The
// implementations live in the peer libraries (peers_pcl_registration.cpp in vkslam_bench_pcl,
// peers_open3d_registration.cpp in vkslam_bench_open3d), never see vkslam's headers and are built
// without -march=native.
//
// Conventions:
// - A cloud is `count` points, 3 floats each (x y z, metres), optionally with as many normals
//   (3 floats, unit). Points must be finite; a peer function throws std::invalid_argument on a
//   null pointer with count > 0, a non-finite point, or an empty target.
// - Matrices are 4x4 row-major, 16 doubles (PeerMatrix4 of peers_odometry.h). T_target_source
//   maps source points into the target frame: p_target = T p_source. Every registration starts
//   from the caller's T_init (the peers' "guess" / "init") and returns T_target_source in full
//   (not the increment).
// - Times are wall-clock milliseconds of one call (std::chrono::steady_clock); a result holds
//   one per timed run, after `warmup` untimed runs; compare medians. Copying the caller's floats
//   into the peer's own cloud type is outside every timed part.
// - Threads: PCL's KdTreeFLANN queries, IterativeClosestPoint and GeneralizedIterativeClosestPoint
//   (1.13) have no parallel loop: 1 thread. Open3D parallelises registration with OpenMP; its
//   functions here call omp_set_num_threads(threads) first (threads <= 0: leave OpenMP's
//   default), report omp_get_max_threads() as `threads`, and restore the previous count.
#pragma once

#include <array>
#include <cstddef>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "peers_odometry.h"  // PeerMatrix4

namespace vkslam {
namespace bench {

// A borrowed cloud; the pointers must stay valid during the call.
struct PeerCloud {
  const float* xyz = nullptr;  // count * 3 floats
  size_t count = 0;
  const float* normals = nullptr;  // nullptr or count * 3 floats (unit normals)
};

// ---------------------------------------------------------------------------------------------
// 1-NN queries with a maximum radius.

enum class PeerLoop {
  kSerial,  // one thread, a plain loop over queries (how a single-threaded caller uses the peer)
  kOpenMp,  // #pragma omp parallel for over queries, schedule(static), on the same const tree
};

struct NearestNeighbourResult {
  std::vector<double> build_ms;  // per timed run: building the peer's tree on the target
  std::vector<double> query_ms;  // per timed run: all queries (the tree already built)
  double median_build_ms = 0, median_query_ms = 0;
  double queries_per_s = 0;  // queries / median_query_ms
  int threads = 1;
  int warmup = 0;
  // Per query, from the last run: the target index of the nearest point within max_radius_m and
  // its squared distance (m^2; PCL computes it in float, Open3D in double), or -1 and +infinity
  // when there is none. Ties between equidistant target points go the peer's way.
  std::vector<int> index;
  std::vector<double> squared_distance;
  int found = 0;  // queries with index >= 0
  std::string version;
  std::vector<std::pair<std::string, std::string>> settings;  // what was set on the peer
};

// pcl::KdTreeFLANN<PointXYZ> (setInputCloud builds it; default epsilon 0, sorted), then for each
// query nearestKSearch(q, k = 1) and a check squared distance <= max_radius_m^2 (not
// radiusSearch with max_nn = 1: the 1-NN search is what PCL's ICP correspondence estimation
// calls per source point, and it always returns the nearest point).
// threads: for PeerLoop::kOpenMp (<= 0: OpenMP's default); the previous count is restored.
NearestNeighbourResult RunPclNearestNeighbours(const PeerCloud& target, const PeerCloud& queries,
                                               double max_radius_m, PeerLoop loop, int threads,
                                               int warmup, int runs);

// open3d::geometry::KDTreeFlann (0.16: nanoflann over double copies of the points; the
// constructor builds it), then for each query SearchHybrid(q, max_radius_m, max_nn = 1), which
// is what Open3D's RegistrationICP calls per source point.
NearestNeighbourResult RunOpen3dNearestNeighbours(const PeerCloud& target, const PeerCloud& queries,
                                                  double max_radius_m, PeerLoop loop, int threads,
                                                  int warmup, int runs);

// ---------------------------------------------------------------------------------------------
// Whole registrations.

enum class PeerRegistrationMethod {
  kOpen3dPointToPoint,  // RegistrationICP + TransformationEstimationPointToPoint(false)
  kOpen3dPointToPlane,  // RegistrationICP + TransformationEstimationPointToPlane() (no kernel)
  kOpen3dGeneralized,   // RegistrationGeneralizedICP + TransformationEstimationForGeneralizedICP
  kPclIcp,              // pcl::IterativeClosestPoint<PointXYZ, PointXYZ> (SVD estimation)
  kPclGicp,             // pcl::GeneralizedIterativeClosestPoint<PointXYZ, PointXYZ>
};
inline const char* PeerRegistrationMethodName(PeerRegistrationMethod method) {
  switch (method) {
    case PeerRegistrationMethod::kOpen3dPointToPoint:
      return "Open3D ICP point-to-point";
    case PeerRegistrationMethod::kOpen3dPointToPlane:
      return "Open3D ICP point-to-plane";
    case PeerRegistrationMethod::kOpen3dGeneralized:
      return "Open3D GICP";
    case PeerRegistrationMethod::kPclIcp:
      return "PCL ICP";
    case PeerRegistrationMethod::kPclGicp:
      return "PCL GICP";
  }
  return "?";
}

// Where Open3D point-to-plane gets the target normals (the other methods ignore this).
enum class PeerNormals {
  kGiven,     // target.normals (required), e.g. vkslam's own: the comparison of the solver alone
  kEstimate,  // EstimateNormals(KDTreeSearchParamHybrid(normal_radius_m, normal_max_nn)) on the
              // target, timed separately in normals_ms and NOT inside wall_ms
};

struct PeerRegistrationOptions {
  double max_correspondence_distance_m = 0.01;
  int max_iterations = 30;
  // Open3D ICPConvergenceCriteria (its defaults): stop when both the change of fitness and of
  // inlier RMSE fall below these.
  double relative_fitness = 1e-6;
  double relative_rmse = 1e-6;
  // PCL ICP (its defaults): setTransformationEpsilon (squared translation change between
  // iterations; 0 = off) and setEuclideanFitnessEpsilon (absolute change of the mean squared
  // correspondence distance; -max = off); PCL's DefaultConvergenceCriteria also stops on a
  // relative MSE change < 1e-5. PCL GICP keeps its own defaults (transformation epsilon 5e-4,
  // rotation epsilon 2e-3, both on the change of the matrix elements) unless
  // gicp_transformation_epsilon > 0.
  double transformation_epsilon = 0.0;
  double euclidean_fitness_epsilon = -std::numeric_limits<double>::max();
  double gicp_transformation_epsilon = 0.0;
  // PCL GICP's BFGS stops when the gradient is below these (PCL defaults 1e-2 each). The
  // gradient scales with the cloud's size, so on a 15 cm object such as the Stanford bunny the
  // defaults stop the optimiser almost at once; <= 0 keeps PCL's default.
  double gicp_translation_gradient_tolerance = 0.0;
  double gicp_rotation_gradient_tolerance = 0.0;
  // PCL GICP: setCorrespondenceRandomness, neighbours per covariance (PCL default 20). Open3D's
  // GICP fixes 20 (EstimateNormals(KDTreeSearchParamKNN(20)) inside the call, as the paper).
  int gicp_k_correspondences = 20;
  PeerNormals normals = PeerNormals::kEstimate;
  double normal_radius_m = 0.005;
  int normal_max_nn = 30;
  int threads = 1;  // Open3D only (see above)
  int warmup = 1;
  int runs = 3;
  // Open3D: count the iterations in one extra untimed run (PeerRegistrationResult::iterations).
  bool count_iterations = true;
};

struct PeerRegistrationResult {
  PeerMatrix4 T_target_source{};  // of the last run
  // Iterations done in the last run; -1 where the peer does not report it (see
  // iterations_source). Open3D: counted from its debug log lines ("ICP Iteration #k") in one
  // extra untimed run with the debug level on; PCL: the protected nr_iterations_ read through a
  // subclass.
  int iterations = -1;
  std::string iterations_source;
  // PCL hasConverged() (GICP also sets it when it hits max_iterations); Open3D:
  // iterations < max_iterations.
  bool converged = false;
  // Per timed run: everything the peer does for one pair, on a fresh registration object: its
  // target tree, GICP covariances, the iterations. Open3D point-to-plane normals are not in it.
  std::vector<double> wall_ms;
  double median_ms = 0;
  // Pre-processing done once, untimed by wall_ms: Open3D normal estimation for kEstimate.
  double normals_ms = 0;
  // Open3D's own measures at the result (RegistrationResult): fitness = inlier correspondences /
  // source points, inlier_rmse (m). PCL: fitness_score = getFitnessScore(max distance), the mean
  // squared nearest-neighbour distance (m^2) of the source points within that distance. NaN
  // where the peer has no such measure.
  double fitness = std::numeric_limits<double>::quiet_NaN();
  double inlier_rmse = std::numeric_limits<double>::quiet_NaN();
  double fitness_score = std::numeric_limits<double>::quiet_NaN();
  int source_points = 0, target_points = 0;
  int threads = 1;
  std::string version;
  std::vector<std::pair<std::string, std::string>> settings;  // what was set on the peer
};

// The Open3D methods and the PCL methods live in different libraries; these dispatch on
// `method` and throw std::invalid_argument for a method of the other peer.
PeerRegistrationResult RunOpen3dRegistration(const PeerCloud& source, const PeerCloud& target,
                                             const PeerMatrix4& T_init,
                                             PeerRegistrationMethod method,
                                             const PeerRegistrationOptions& options);
PeerRegistrationResult RunPclRegistration(const PeerCloud& source, const PeerCloud& target,
                                          const PeerMatrix4& T_init, PeerRegistrationMethod method,
                                          const PeerRegistrationOptions& options);

// ---------------------------------------------------------------------------------------------
// Cloud preparation with the peers' own code (for the check program, untimed there).

// Reads x y z of every vertex of a PLY or PCD file with open3d::io::ReadPointCloud (extra PLY
// elements and PCD fields are ignored; non-finite points dropped). Throws std::runtime_error.
std::vector<float> ReadCloudOpen3d(const std::string& path);

// Voxel-grid filters: one point per occupied voxel (the centroid of its points). PCL:
// pcl::VoxelGrid<PointXYZ> with setLeafSize(leaf, leaf, leaf); Open3D:
// PointCloud::VoxelDownSample(leaf). The two grids are anchored differently (PCL: voxel
// floor(p / leaf), a grid through the origin; Open3D: floor((p - min + leaf / 2) / leaf)), so
// they do not give the same points.
std::vector<float> VoxelDownsamplePcl(const PeerCloud& cloud, float leaf_m);
std::vector<float> VoxelDownsampleOpen3d(const PeerCloud& cloud, double leaf_m);

}  // namespace bench
}  // namespace vkslam
