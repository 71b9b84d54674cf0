// PCL peer: IntegralImageNormalEstimation on an organized cloud. Built without -march=native
// (see peers.h).
#include <pcl/features/integral_image_normal.h>
#include <pcl/pcl_config.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "peers.h"

namespace vkslam {
namespace bench {
namespace {

pcl::PointCloud<pcl::PointXYZ>::Ptr MakeOrganizedCloud(const PeerFrame& frame, int* finite) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->width = static_cast<uint32_t>(frame.width);
  cloud->height = static_cast<uint32_t>(frame.height);
  cloud->is_dense = false;
  cloud->points.resize(size_t(frame.width) * size_t(frame.height));
  *finite = 0;
  for (int v = 0; v < frame.height; ++v) {
    for (int u = 0; u < frame.width; ++u) {
      const size_t i = size_t(v) * size_t(frame.width) + size_t(u);
      pcl::PointXYZ& p = cloud->points[i];
      const uint16_t d = frame.depth[i];
      if (d == 0) {
        p.x = p.y = p.z = nan;
        continue;
      }
      const float z = float(d) / frame.depth_scale;
      p.x = (float(u) - frame.cx) * z / frame.fx;
      p.y = (float(v) - frame.cy) * z / frame.fy;
      p.z = z;
      ++*finite;
    }
  }
  return cloud;
}

}  // namespace

PeerResult RunPclIntegralImageNormals(const PeerFrame& frame, PclMethod method,
                                      float max_depth_change_factor, float normal_smoothing_size,
                                      int warmup, int runs) {
  using Estimator = pcl::IntegralImageNormalEstimation<pcl::PointXYZ, pcl::Normal>;
  PeerResult result;
  result.version = "PCL " PCL_VERSION_PRETTY;
  result.threads = 1;  // IntegralImageNormalEstimation has no parallel loop
  result.warmup = warmup;

  const pcl::PointCloud<pcl::PointXYZ>::Ptr cloud = MakeOrganizedCloud(frame, &result.input_points);

  Estimator estimator;
  estimator.setNormalEstimationMethod(method == PclMethod::kCovarianceMatrix
                                          ? Estimator::COVARIANCE_MATRIX
                                          : Estimator::AVERAGE_3D_GRADIENT);
  estimator.setMaxDepthChangeFactor(max_depth_change_factor);
  estimator.setNormalSmoothingSize(normal_smoothing_size);
  result.settings = {
      {"class", "pcl::IntegralImageNormalEstimation<PointXYZ, Normal>"},
      {"method", method == PclMethod::kCovarianceMatrix ? "COVARIANCE_MATRIX"
                                                         : "AVERAGE_3D_GRADIENT"},
      {"setMaxDepthChangeFactor", std::to_string(max_depth_change_factor)},
      {"setNormalSmoothingSize", std::to_string(normal_smoothing_size)},
      {"border_policy", "BORDER_POLICY_IGNORE (default)"},
      {"depth_dependent_smoothing", "false (default)"},
      {"timed", "setInputCloud (builds integral images) + compute()"},
  };

  pcl::PointCloud<pcl::Normal> normals;
  using Clock = std::chrono::steady_clock;
  for (int i = 0; i < warmup + runs; ++i) {
    const Clock::time_point start = Clock::now();
    estimator.setInputCloud(cloud);
    estimator.compute(normals);
    const Clock::time_point stop = Clock::now();
    if (i >= warmup) {
      result.wall_ms.push_back(std::chrono::duration<double, std::milli>(stop - start).count());
    }
  }

  const size_t n = size_t(frame.width) * size_t(frame.height);
  const bool same_shape = normals.width == cloud->width && normals.height == cloud->height &&
                          normals.size() == n;
  int normal_at_nan_input = 0;
  result.normals_xyz.assign(3 * n, std::numeric_limits<float>::quiet_NaN());
  if (same_shape) {
    for (size_t i = 0; i < n; ++i) {
      const pcl::Normal& q = normals[i];
      if (!std::isfinite(q.normal_x) || !std::isfinite(q.normal_y) ||
          !std::isfinite(q.normal_z)) {
        continue;
      }
      if (!std::isfinite(cloud->points[i].z)) {
        ++normal_at_nan_input;
        continue;
      }
      result.normals_xyz[3 * i + 0] = q.normal_x;
      result.normals_xyz[3 * i + 1] = q.normal_y;
      result.normals_xyz[3 * i + 2] = q.normal_z;
      ++result.valid_normals;
    }
  }
  result.layout_ok = same_shape && normal_at_nan_input == 0;
  result.layout_check =
      "output " + std::to_string(normals.width) + "x" + std::to_string(normals.height) +
      " (input " + std::to_string(cloud->width) + "x" + std::to_string(cloud->height) + "), " +
      std::to_string(normal_at_nan_input) + " normals at NaN input points";
  result.bytes_moved = double(n) * double(sizeof(pcl::PointXYZ) + sizeof(pcl::Normal));
  result.bytes_formula = "w*h*(sizeof(PointXYZ)=" + std::to_string(sizeof(pcl::PointXYZ)) +
                         " in + sizeof(Normal)=" + std::to_string(sizeof(pcl::Normal)) +
                         " out); integral images not counted";
  return result;
}

}  // namespace bench
}  // namespace vkslam
