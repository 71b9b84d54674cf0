// Open3D peers: legacy PointCloud::EstimateNormals with a k-nearest-neighbour search, and
// PointCloud::SegmentPlane (RANSAC). Built without -march=native (see peers.h).
#include <open3d/Open3DConfig.h>
#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/utility/Parallel.h>
#include <open3d/utility/Random.h>

#include <chrono>
#include <limits>
#include <string>
#include <tuple>

#include "peers.h"

namespace vkslam {
namespace bench {

PeerResult RunOpen3dKnnNormals(const PeerFrame& frame, int knn, int warmup, int runs) {
  PeerResult result;
  result.version = "Open3D " OPEN3D_VERSION;
  result.threads = open3d::utility::EstimateMaxThreads();
  result.warmup = warmup;

  open3d::geometry::PointCloud cloud;
  std::vector<size_t> pixel_of_point;
  const size_t n = size_t(frame.width) * size_t(frame.height);
  for (int v = 0; v < frame.height; ++v) {
    for (int u = 0; u < frame.width; ++u) {
      const size_t i = size_t(v) * size_t(frame.width) + size_t(u);
      const uint16_t d = frame.depth[i];
      if (d == 0) continue;
      const float z = float(d) / frame.depth_scale;
      const float x = (float(u) - frame.cx) * z / frame.fx;
      const float y = (float(v) - frame.cy) * z / frame.fy;
      cloud.points_.emplace_back(x, y, z);
      pixel_of_point.push_back(i);
    }
  }
  result.input_points = static_cast<int>(cloud.points_.size());
  result.settings = {
      {"call", "geometry::PointCloud::EstimateNormals (legacy)"},
      {"search", "KDTreeSearchParamKNN(" + std::to_string(knn) + ")"},
      {"fast_normal_computation", "true (default)"},
      {"timed", "EstimateNormals (includes its k-d tree build); normals_ cleared before"},
  };

  const open3d::geometry::KDTreeSearchParamKNN search(knn);
  using Clock = std::chrono::steady_clock;
  for (int i = 0; i < warmup + runs; ++i) {
    // Without existing normals Open3D does not re-orient to them, so each call does the same.
    cloud.normals_.clear();
    const Clock::time_point start = Clock::now();
    cloud.EstimateNormals(search);
    const Clock::time_point stop = Clock::now();
    if (i >= warmup) {
      result.wall_ms.push_back(std::chrono::duration<double, std::milli>(stop - start).count());
    }
  }

  result.normals_xyz.assign(3 * n, std::numeric_limits<float>::quiet_NaN());
  if (cloud.normals_.size() == cloud.points_.size()) {
    for (size_t k = 0; k < cloud.normals_.size(); ++k) {
      const Eigen::Vector3d& q = cloud.normals_[k];
      if (!q.allFinite() || q.squaredNorm() == 0.0) continue;
      const size_t i = pixel_of_point[k];
      result.normals_xyz[3 * i + 0] = float(q.x());
      result.normals_xyz[3 * i + 1] = float(q.y());
      result.normals_xyz[3 * i + 2] = float(q.z());
      ++result.valid_normals;
    }
    result.layout_check = "unorganized output scattered back to pixels by index";
  } else {
    result.layout_ok = false;
    result.layout_check = "normals_.size() != points_.size()";
  }
  result.bytes_moved = double(cloud.points_.size()) * 2.0 * sizeof(Eigen::Vector3d);
  result.bytes_formula = "valid_points*(24 B Vector3d point in + 24 B normal out); k-d tree not "
                         "counted";
  return result;
}

PeerPlaneResult RunOpen3dSegmentPlane(const PeerFrame& frame, double distance_threshold_m,
                                      int ransac_n, int iterations, unsigned seed, int warmup,
                                      int runs) {
  PeerPlaneResult result;
  result.version = "Open3D " OPEN3D_VERSION;
  result.threads = open3d::utility::EstimateMaxThreads();
  result.warmup = warmup;
  open3d::geometry::PointCloud cloud;
  std::vector<size_t> pixel_of_point;
  const size_t n = size_t(frame.width) * size_t(frame.height);
  for (int v = 0; v < frame.height; ++v) {
    for (int u = 0; u < frame.width; ++u) {
      const size_t i = size_t(v) * size_t(frame.width) + size_t(u);
      const uint16_t d = frame.depth[i];
      if (d == 0) continue;
      const float z = float(d) / frame.depth_scale;
      cloud.points_.emplace_back((float(u) - frame.cx) * z / frame.fx,
                                 (float(v) - frame.cy) * z / frame.fy, z);
      pixel_of_point.push_back(i);
    }
  }
  result.input_points = static_cast<int>(cloud.points_.size());
  result.settings = {
      {"call", "geometry::PointCloud::SegmentPlane (legacy, RANSAC, one plane)"},
      {"distance_threshold", std::to_string(distance_threshold_m)},
      {"ransac_n", std::to_string(ransac_n)},
      {"num_iterations", std::to_string(iterations)},
      {"probability", "0.99999999 (default)"},
      {"seed", "utility::random::Seed(" + std::to_string(seed) +
                   ") before each call; iterations run in parallel, so with several threads "
                   "the sample order can still vary"},
      {"timed", "SegmentPlane"},
  };
  Eigen::Vector4d model = Eigen::Vector4d::Zero();
  std::vector<size_t> inliers;
  using Clock = std::chrono::steady_clock;
  for (int i = 0; i < warmup + runs; ++i) {
    open3d::utility::random::Seed(static_cast<int>(seed));
    const Clock::time_point start = Clock::now();
    std::tie(model, inliers) = cloud.SegmentPlane(distance_threshold_m, ransac_n, iterations);
    const Clock::time_point stop = Clock::now();
    if (i >= warmup) {
      result.wall_ms.push_back(std::chrono::duration<double, std::milli>(stop - start).count());
    }
  }
  result.labels.assign(n, 0);
  if (!inliers.empty()) {
    PeerPlane plane;
    plane.a = model[0], plane.b = model[1], plane.c = model[2], plane.d = model[3];
    plane.peer_inliers = static_cast<int>(inliers.size());
    for (size_t k : inliers) {
      if (k < pixel_of_point.size() && result.labels[pixel_of_point[k]] == 0) {
        result.labels[pixel_of_point[k]] = 1;
        ++plane.inliers;
      }
    }
    result.planes.push_back(plane);
  }
  return result;
}

}  // namespace bench
}  // namespace vkslam
