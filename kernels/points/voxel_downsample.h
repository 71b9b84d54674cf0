// Voxel-grid downsampling of a point cloud on the spatial hash grid
// (kernels/search/spatial_grid.h).
//
// Voxels are the grid's cells: p lies in voxel floor(p * (1 / voxel_size_m)) (float32, as
// PointGrid). The output holds one point per occupied voxel, in the order of each voxel's
// lowest input index (first occurrence), so both backends and repeated runs give the same cloud:
//   points       the centroid of the voxel's points;
//   normals      (if the input has them) the mean normal, normalised; (0, 0, 0) where the
//                voxel's normals cancel (mean shorter than 1e-3);
//   colours      (if present) the mean colour;
//   intensities  (if present) the mean intensity.
// Unorganized output (height 1).
//
// Backends: Vulkan builds the grid over all points on the device; the CPU backend makes one
// serial pass in index order over a cell table sized for the voxels (not the points), then
// the means in parallel. Both give the same sums, so the same cloud.
//
// Determinism and accuracy: sums are integers (64-bit as uint pairs; no float atomics), so the
// two backends agree bit for bit on devices with correctly rounded float division and square
// root (lavapipe; the normalisation uses both). Each quantity is quantized to 2^-20 of its range
// before summing, and the mean is truncated to that step: positions to voxel_size_m * 2^-20
// (offsets from the voxel's lowest corner), normal components to 2 * 2^-20 before the
// normalisation, colours to 2^-20, intensities to (max - min) * 2^-20 of the input's range.
// Against a double-precision centroid the error is at most that step plus float32 rounding
// of the coordinates (kVoxelCentroidTolerance gives the bound the tests use).
//
// Errors (vkslam::Error): kInvalidArgument for a cloud failing CheckPointCloud(cloud, "cloud",
// {min_points = 1}), a voxel_size_m that is not finite and > 0, a point 2^24 or more voxels
// from the origin (named); kUnsupported for 2^24 or more points, or, on Vulkan, a buffer beyond
// the device's maxStorageBufferRange (named with both sizes).
#pragma once

#include "vkslam/engine/context.h"
#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {

// |centroid - double-precision mean| <= kVoxelCentroidTolerance * voxel_size_m +
// 4 * float epsilon * |centroid| per coordinate.
constexpr double kVoxelCentroidTolerance = 2.0 / 1048576.0;

PointCloud VoxelDownsample(Context& context, const PointCloud& cloud, float voxel_size_m);

}  // namespace vkslam
