// vkslam::PointCloud — an unorganized (or organized) 3D point set with optional attributes, the
// input and output type of the point-cloud kernels (voxel downsampling, k-NN normals, sampling,
// correspondence search) and of ICP registration.
//
// Every attribute array is either empty (absent) or holds exactly points.size() entries.
//   points       x y z, in the file's unit (metres for every bundled dataset); any finite value.
//   normals      unit normals (|n| = 1 within 1e-3), or (0, 0, 0) for "no normal here".
//   colours      r g b in [0, 1].
//   intensities  the sensor's return intensity or luminance, any finite value.
// Organized clouds (PCD with height > 1, range grids) keep width x height = points.size() in
// raster order, (u, v) = (column, row); unorganized clouds have height == 1, width = size.
// A point that is missing in an organized cloud is stored as NaN x y z; kernels that need finite
// points reject it (CheckPointCloud) unless they say they skip it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace vkslam {

struct PointCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> normals;
  std::vector<Eigen::Vector3f> colours;
  std::vector<float> intensities;
  int width = 0;   // points.size() for unorganized clouds
  int height = 1;  // > 1 only for organized clouds

  size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  bool has_normals() const { return !normals.empty(); }
  bool has_colours() const { return !colours.empty(); }
  bool has_intensities() const { return !intensities.empty(); }
  bool organized() const { return height > 1; }
};

// Makes an unorganized cloud of `points` (no attributes).
PointCloud MakePointCloud(std::vector<Eigen::Vector3f> points);

// What CheckPointCloud demands beyond the layout rules above.
struct PointCloudRequirements {
  size_t min_points = 1;           // fewer: "has N points, needs at least M"
  bool finite_points = true;       // a NaN / inf coordinate is an error (the index is named)
  bool normals = false;            // normals must be present (and finite)
  bool colours = false;
  bool intensities = false;
  // Largest |coordinate| accepted: kernels quantize positions (voxel keys, fixed-point sums),
  // and float32 has 24 bits; beyond this they would silently merge points.
  float max_abs_coordinate = 1.0e6f;
};

// Throws vkslam::Error (kInvalidArgument) naming `what` (e.g. "source cloud"), the rule broken
// and the first offending index: attribute arrays of the wrong size, width * height !=
// size(), too few points, a non-finite point / normal / intensity, a coordinate beyond
// max_abs_coordinate, a colour outside [0, 1].
void CheckPointCloud(const PointCloud& cloud, const std::string& what,
                     const PointCloudRequirements& requirements = {});

// Removes the points with a non-finite coordinate (an organized cloud's missing points) and
// their attributes, keeping the order of the others; returns how many were removed. The result
// is unorganized (height 1, width = size) when any point was removed, else left as it was.
size_t RemoveNonFinitePoints(PointCloud* cloud);

// What a compatible-point search compares between two points: the cloud's intensities, or for a
// cloud with colours and no intensities their luminance 0.299 r + 0.587 g + 0.114 b (ITU-R
// BT.601), or nothing (empty).
std::vector<float> MatchingIntensities(const PointCloud& cloud);

}  // namespace vkslam
