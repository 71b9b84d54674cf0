// k-NN normals (PCA) and GICP covariances of an unorganized point set, from neighbour lists the
// caller supplies (FindKNearest in kernels/search/correspondences.h builds them; any N x k list works).
//
// Inputs
//   points      N points, any frame, metres (or any unit: everything below scales with it);
//               every coordinate finite. N = 0 gives empty results.
//   neighbours  N x k row-major indices into `points`, k >= 1: row i lists point i's
//               neighbours (normally the point itself first, when the lists come from the cloud
//               itself). -1 marks an empty slot; rows need not be sorted; a duplicate index
//               counts twice. Every entry is -1 or in [0, N).
//
// Per point i, over its usable (non -1) neighbours q_j, with d_j = q_j - p_i:
//   mean offset  m = mean(d_j); covariance C = mean((d_j - m)(d_j - m)^T) (two passes, centred
//                on the point itself, so float precision holds on scans far from the origin,
//                e.g. LiDAR returns at 70 m).
//   normal       unit eigenvector of C's smallest eigenvalue lambda0, oriented toward the
//                viewpoint: dot(n, viewpoint - p_i) >= 0 (PCL's rule; the default viewpoint, the
//                origin, is the sensor of a scan in its own frame, as Open3D assumes).
//   curvature    lambda0 / (lambda0 + lambda1 + lambda2) in [0, 1/3] (Pauly's surface
//                variation, PCL's curvature): 0 on a plane.
//   GICP covariance (Segal, Haehnel, Thrun 2009, sec. III-B, "plane-to-plane"): C with its
//                eigenvalues replaced by (epsilon, 1, 1) in its eigenvector basis, i.e.
//                I - (1 - epsilon) n n^T: a disc of unit spread and thickness epsilon (in units
//                of the point coordinates squared), as fast_gicp / small_gicp regularise.
// Invalid points: fewer than min_neighbours usable neighbours, or a collinear / coincident
// neighbourhood (lambda1 <= 1e-5 (lambda0 + lambda1 + lambda2): no plane is defined). Their
// normal is (0, 0, 0), curvature 0, covariance all zero; valid normals have |n| = 1 within 1e-6.
//
// Eigen solver: the closed-form 3x3 solver of kernels/image/normals.h (shaders/common/normals.glsl,
// Newton on the characteristic cubic, no transcendental functions), accurate to float
// precision wherever lambda0 < lambda1 / 3 (every surface-like neighbourhood); measured against
// Eigen::SelfAdjointEigenSolver in double in tests/kernels/points/point_normals_test.cpp.
//
// Backends and parity: both run the same per-point math (shaders/common/point_normals.glsl);
// the Vulkan path is one upload, one dispatch, one download (one submit). Valid masks are
// identical; normals agree within kPointNormalParityMaxAngleRad, curvature within
// kPointCurvatureParityAbs, covariance entries within kGicpCovarianceParityAbs. They are not
// bit-identical: measured on lavapipe, about half the points differ in the last bits (worst
// 3e-5 rad, curvature 1.3e-6, covariance 2.5e-5), as device sqrt / division round differently.
//
// Errors (vkslam::Error, kInvalidArgument, naming the offending index / value): k < 1,
// indices.size() != N * k, an index outside [-1, N), a non-finite point, min_neighbours
// outside [3, k], a non-finite viewpoint, epsilon outside (0, 1]. Buffers beyond the device's
// maxStorageBufferRange (128 MiB on lavapipe: 8 M points, or N * k > 32 M indices) are refused
// with kUnsupported naming the buffer and its size, as is N * k beyond the int32 range.
// Nothing the caller passed is modified.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "vkslam/engine/context.h"

namespace vkslam {

// N x k neighbour indices into a point array, -1 padded, row-major (row i = point i).
struct NeighbourLists {
  int k = 0;
  std::vector<int32_t> indices;
};

struct PointNormalOptions {
  // Fewer usable neighbours than this (the point itself included when listed): invalid. In
  // [3, k]: three points are the fewest that span a plane.
  int min_neighbours = 3;
  // Normals point toward it: dot(n, viewpoint - p) >= 0. Same frame and unit as the points.
  Eigen::Vector3f viewpoint = Eigen::Vector3f::Zero();

  // Empty when every field is in range, else the first broken rule naming the field. That
  // min_neighbours <= the neighbour lists' k is checked by EstimatePointNormals.
  std::string Validate() const;
};

// One entry per point; invalid points hold (0, 0, 0) and curvature 0.
struct PointNormals {
  std::vector<Eigen::Vector3f> normals;
  std::vector<float> curvature;
};

// Parity tolerances between the CPU and Vulkan backends (see tests/kernels/points/point_normals_test.cpp).
constexpr double kPointNormalParityMaxAngleRad = 1e-3;
constexpr double kPointCurvatureParityAbs = 1e-4;
constexpr double kGicpCovarianceParityAbs = 1e-4;

PointNormals EstimatePointNormals(Context& context, const std::vector<Eigen::Vector3f>& points,
                                  const NeighbourLists& neighbours,
                                  const PointNormalOptions& options = {});

// GICP covariances, upper triangle (xx, xy, xz, yy, yz, zz) per point; all zero where invalid
// (same rule as EstimatePointNormals with min_neighbours). epsilon in (0, 1]: 1e-3 is the
// value of Segal et al. and fast_gicp.
struct PointCovariances {
  std::vector<Eigen::Matrix<float, 6, 1>> upper;
};
PointCovariances EstimateGicpCovariances(Context& context,
                                         const std::vector<Eigen::Vector3f>& points,
                                         const NeighbourLists& neighbours, float epsilon = 1e-3f,
                                         int min_neighbours = 3);

// The full symmetric 3x3 matrix of one PointCovariances entry.
inline Eigen::Matrix3f CovarianceMatrix(const Eigen::Matrix<float, 6, 1>& u) {
  Eigen::Matrix3f c;
  c << u[0], u[1], u[2], u[1], u[3], u[4], u[2], u[4], u[5];
  return c;
}

}  // namespace vkslam
