// PCL peer: IntegralImageNormalEstimation and OrganizedMultiPlaneSegmentation on an organized
// cloud. Built without -march=native (see peers.h).
#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/common/angles.h>
#include <pcl/features/integral_image_normal.h>
#include <pcl/pcl_config.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/organized_multi_plane_segmentation.h>
#include <pcl/segmentation/planar_region.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <string>
#include <vector>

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

PeerPlaneResult RunPclOrganizedPlanes(const PeerFrame& frame, const PclPlaneOptions& options,
                                      bool include_normals, int warmup, int runs) {
  using Estimator = pcl::IntegralImageNormalEstimation<pcl::PointXYZ, pcl::Normal>;
  using Segmenter = pcl::OrganizedMultiPlaneSegmentation<pcl::PointXYZ, pcl::Normal, pcl::Label>;
  PeerPlaneResult result;
  result.version = "PCL " PCL_VERSION_PRETTY;
  result.threads = 1;  // neither class has a parallel loop
  result.warmup = warmup;
  const pcl::PointCloud<pcl::PointXYZ>::Ptr cloud = MakeOrganizedCloud(frame, &result.input_points);

  Estimator estimator;
  estimator.setNormalEstimationMethod(Estimator::COVARIANCE_MATRIX);
  estimator.setMaxDepthChangeFactor(options.max_depth_change_factor);
  estimator.setNormalSmoothingSize(options.normal_smoothing_size);
  Segmenter segmenter;
  segmenter.setMinInliers(static_cast<unsigned>(options.min_inliers));
  segmenter.setAngularThreshold(pcl::deg2rad(options.angular_threshold_deg));
  segmenter.setDistanceThreshold(options.distance_threshold_m);
  char text[64];
  std::snprintf(text, sizeof(text), "%g deg", options.angular_threshold_deg);
  const std::string angular = text;
  std::snprintf(text, sizeof(text), "%g m", options.distance_threshold_m);
  const std::string distance = text;
  result.settings = {
      {"class", "pcl::OrganizedMultiPlaneSegmentation<PointXYZ, Normal, Label>::segmentAndRefine"},
      {"setMinInliers", std::to_string(options.min_inliers)},
      {"setAngularThreshold", angular},
      {"setDistanceThreshold", distance},
      {"maximum_curvature", std::to_string(segmenter.getMaximumCurvature()) + " (default)"},
      {"comparators", "PlaneComparator / PlaneRefinementComparator (defaults)"},
      {"normals", "IntegralImageNormalEstimation COVARIANCE_MATRIX"},
      {"normals.setMaxDepthChangeFactor", std::to_string(options.max_depth_change_factor)},
      {"normals.setNormalSmoothingSize", std::to_string(options.normal_smoothing_size)},
      {"timed", include_normals
                    ? "normals (setInputCloud + compute) + segmentAndRefine"
                    : "segmentAndRefine only (normals computed once, untimed)"},
  };

  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  if (!include_normals) {
    estimator.setInputCloud(cloud);
    estimator.compute(*normals);
  }
  std::vector<pcl::PlanarRegion<pcl::PointXYZ>,
              Eigen::aligned_allocator<pcl::PlanarRegion<pcl::PointXYZ>>> regions;
  std::vector<pcl::ModelCoefficients> coefficients;
  std::vector<pcl::PointIndices> inliers;
  pcl::PointCloud<pcl::Label>::Ptr labels(new pcl::PointCloud<pcl::Label>);
  std::vector<pcl::PointIndices> label_indices;
  std::vector<pcl::PointIndices> boundary_indices;
  using Clock = std::chrono::steady_clock;
  for (int i = 0; i < warmup + runs; ++i) {
    regions.clear();
    coefficients.clear();
    inliers.clear();
    label_indices.clear();
    boundary_indices.clear();
    // OrganizedConnectedComponentSegmentation::segment only resize()s the label cloud, so labels
    // left from the previous call survive and index past its union-find table (a crash): start
    // every call from an empty cloud.
    labels->clear();
    const Clock::time_point start = Clock::now();
    if (include_normals) {
      estimator.setInputCloud(cloud);
      estimator.compute(*normals);
    }
    segmenter.setInputNormals(normals);
    segmenter.setInputCloud(cloud);
    segmenter.segmentAndRefine(regions, coefficients, inliers, labels, label_indices,
                               boundary_indices);
    const Clock::time_point stop = Clock::now();
    if (i >= warmup) {
      result.wall_ms.push_back(std::chrono::duration<double, std::milli>(stop - start).count());
    }
  }

  // PCL's label cloud holds connected-component labels (small components included, invalid
  // points a huge value); region k is the component its first inlier carries, as
  // segmentAndRefine itself assumes when it extracts each region's boundary.
  const size_t n = size_t(frame.width) * size_t(frame.height);
  result.labels.assign(n, 0);
  if (labels->size() != n || coefficients.size() != inliers.size() || coefficients.size() > 65535) {
    throw std::runtime_error("OrganizedMultiPlaneSegmentation: unexpected output layout (" +
                             std::to_string(labels->size()) + " labels for " + std::to_string(n) +
                             " pixels, " + std::to_string(coefficients.size()) + " models, " +
                             std::to_string(inliers.size()) + " inlier lists)");
  }
  std::map<uint32_t, uint16_t> region_of_component;
  for (size_t k = 0; k < inliers.size(); ++k) {
    if (inliers[k].indices.empty()) continue;
    region_of_component.emplace((*labels)[inliers[k].indices[0]].label, uint16_t(k + 1));
  }
  result.planes.resize(coefficients.size());
  for (size_t k = 0; k < coefficients.size(); ++k) {
    PeerPlane& p = result.planes[k];
    const std::vector<float>& c = coefficients[k].values;
    if (c.size() >= 4) p.a = c[0], p.b = c[1], p.c = c[2], p.d = c[3];
    p.peer_inliers = static_cast<int>(inliers[k].indices.size());
  }
  for (size_t i = 0; i < n; ++i) {
    const auto it = region_of_component.find((*labels)[i].label);
    if (it == region_of_component.end() || !std::isfinite(cloud->points[i].z)) continue;
    result.labels[i] = it->second;
    ++result.planes[it->second - 1].inliers;
  }
  return result;
}

}  // namespace bench
}  // namespace vkslam
