#include "vkslam/kernels/core/point_cloud.h"

#include <cmath>
#include <sstream>

#include "vkslam/engine/error.h"

namespace vkslam {
namespace {

[[noreturn]] void Fail(const std::string& what, const std::string& rule) {
  throw Error(Error::Category::kInvalidArgument, what + ": " + rule);
}

std::string Index(size_t i) { return std::to_string(i); }

template <typename T>
void CheckSize(const std::vector<T>& array, const char* name, const PointCloud& cloud,
               const std::string& what) {
  if (!array.empty() && array.size() != cloud.size()) {
    Fail(what, std::string(name) + " holds " + std::to_string(array.size()) + " entries for " +
                   std::to_string(cloud.size()) + " points (must be empty or equal)");
  }
}

bool Finite(const Eigen::Vector3f& v) { return v.allFinite(); }

}  // namespace

size_t RemoveNonFinitePoints(PointCloud* cloud) {
  const size_t n = cloud->size();
  size_t kept = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!Finite(cloud->points[i])) continue;
    // Attribute arrays of another size are left for CheckPointCloud to report.
    cloud->points[kept] = cloud->points[i];
    if (cloud->normals.size() == n) cloud->normals[kept] = cloud->normals[i];
    if (cloud->colours.size() == n) cloud->colours[kept] = cloud->colours[i];
    if (cloud->intensities.size() == n) cloud->intensities[kept] = cloud->intensities[i];
    ++kept;
  }
  if (kept == n) return 0;
  cloud->points.resize(kept);
  if (cloud->normals.size() == n) cloud->normals.resize(kept);
  if (cloud->colours.size() == n) cloud->colours.resize(kept);
  if (cloud->intensities.size() == n) cloud->intensities.resize(kept);
  cloud->width = int(kept);
  cloud->height = 1;
  return n - kept;
}

PointCloud MakePointCloud(std::vector<Eigen::Vector3f> points) {
  PointCloud cloud;
  cloud.points = std::move(points);
  cloud.width = static_cast<int>(cloud.points.size());
  cloud.height = 1;
  return cloud;
}

void CheckPointCloud(const PointCloud& cloud, const std::string& what,
                     const PointCloudRequirements& req) {
  CheckSize(cloud.normals, "normals", cloud, what);
  CheckSize(cloud.colours, "colours", cloud, what);
  CheckSize(cloud.intensities, "intensities", cloud, what);
  if (cloud.width < 0 || cloud.height < 1 ||
      static_cast<size_t>(cloud.width) * static_cast<size_t>(cloud.height) != cloud.size()) {
    Fail(what, "width x height = " + std::to_string(cloud.width) + " x " +
                   std::to_string(cloud.height) + " does not match its " +
                   std::to_string(cloud.size()) + " points");
  }
  if (cloud.size() < req.min_points) {
    Fail(what, cloud.empty() ? "is empty (needs at least " + std::to_string(req.min_points) +
                                   " points)"
                             : "has " + std::to_string(cloud.size()) +
                                   " points, needs at least " + std::to_string(req.min_points));
  }
  if (req.normals && !cloud.has_normals()) Fail(what, "has no normals (they are required)");
  if (req.colours && !cloud.has_colours()) Fail(what, "has no colours (they are required)");
  if (req.intensities && !cloud.has_intensities()) {
    Fail(what, "has no intensities (they are required)");
  }
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (!Finite(p)) {
      if (req.finite_points) Fail(what, "point " + Index(i) + " is not finite");
      continue;
    }
    if (p.cwiseAbs().maxCoeff() > req.max_abs_coordinate) {
      std::ostringstream s;
      s << "point " << i << " = (" << p.x() << ", " << p.y() << ", " << p.z()
        << ") lies beyond the largest supported |coordinate| " << req.max_abs_coordinate;
      Fail(what, s.str());
    }
  }
  for (size_t i = 0; i < cloud.normals.size(); ++i) {
    if (!Finite(cloud.normals[i])) Fail(what, "normal " + Index(i) + " is not finite");
  }
  for (size_t i = 0; i < cloud.colours.size(); ++i) {
    const Eigen::Vector3f& c = cloud.colours[i];
    if (!Finite(c) || c.minCoeff() < 0.f || c.maxCoeff() > 1.f) {
      Fail(what, "colour " + Index(i) + " is outside [0, 1]");
    }
  }
  for (size_t i = 0; i < cloud.intensities.size(); ++i) {
    if (!std::isfinite(cloud.intensities[i])) {
      Fail(what, "intensity " + Index(i) + " is not finite");
    }
  }
}

std::vector<float> MatchingIntensities(const PointCloud& cloud) {
  if (cloud.has_intensities() || !cloud.has_colours()) return cloud.intensities;
  std::vector<float> luminance(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& c = cloud.colours[i];
    luminance[i] = 0.299f * c.x() + 0.587f * c.y() + 0.114f * c.z();
  }
  return luminance;
}

}  // namespace vkslam
