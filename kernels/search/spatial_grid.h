// vkslam::PointGrid — a voxel hash grid over a target point cloud, the search structure of the
// correspondence search, k-nearest-neighbour queries and voxel downsampling.
//
// Cells: point p lies in cell c = floor(p * (1 / cell_size_m)) per axis (float32 product, then
// floor: a correctly rounded operation on every device, so both backends agree on every cell;
// a point within a float rounding of a cell border may fall on either side of where exact
// division would put it, which no query result depends on). Each occupied cell is one slot of
// an open-addressing hash table (power-of-two size >= 2 x points, linear probing) holding the
// cell coordinates, its owner (the lowest point index in it) and the range of its points in
// cell-ordered copies of the target points.
//
// Backends: on Vulkan the grid is built on the device in one submit (compare-and-swap insert,
// atomicMin owners, atomicAdd counts, a multi-block exclusive scan, a scatter; 32-bit integer
// atomics only) and stays there: searches read the device buffers, nothing is uploaded again.
// On the CPU it is built serially in index order, the first time a search walks its cells (the
// CPU nearest search, ICP's, descends a tree over the same points instead and never needs
// them). Slot positions and the order of points inside a cell may differ between the backends
// and between Vulkan runs; no result depends on either (searches order candidates by distance,
// then index; voxel sums are integers).
//
// The grid copies what it needs from `target` (points; normals and intensities when present)
// and keeps a host copy (target()). It refers to `context`, which must outlive it, and can only
// be searched through a context of the same backend.
//
// Errors (vkslam::Error): kInvalidArgument for a target that fails
// CheckPointCloud(target, "target cloud", {min_points = 1}), a cell_size_m that is not finite
// and > 0, or a point with |coordinate| / cell_size_m >= 2^24 (named with its index); on Vulkan
// kUnsupported when a grid buffer would exceed the device's maxStorageBufferRange (the message
// names the buffer and both sizes).
#pragma once

#include <cstddef>
#include <memory>
#include <string>

#include "vkslam/engine/context.h"
#include "vkslam/engine/enum_names.h"
#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {

struct PointGridOptions {
  // Edge of a cubic cell, metres (the target's units); finite and > 0. Searches are exact
  // within radii up to four cells.
  float cell_size_m = 0.05f;

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

class PointGrid {
 public:
  PointGrid(Context& context, const PointCloud& target, const PointGridOptions& options = {});
  ~PointGrid();
  PointGrid(PointGrid&&) noexcept;
  PointGrid& operator=(PointGrid&&) noexcept;
  PointGrid(const PointGrid&) = delete;
  PointGrid& operator=(const PointGrid&) = delete;

  size_t size() const;            // target points
  float cell_size_m() const;
  size_t occupied_cells() const;  // distinct cells holding at least one point
  Backend backend() const;        // the backend of the context it was built with
  const PointCloud& target() const;

  // Internal (kernels/search/spatial_grid_backends.h): the grid's storage on its backend.
  struct Storage;
  const Storage& storage() const { return *storage_; }

 private:
  std::unique_ptr<Storage> storage_;
};

// The structure ICP's nearest search (IcpTermOptions::device_nearest) walks on the Vulkan
// backend; FindCorrespondences' other searches always walk the grid's cells. The CPU backend
// always walks the tree.
enum class DeviceNearestStructure {
  // The tree on a CPU Vulkan device (lavapipe), the grid on a GPU.
  kAuto,
  // The grid's cells, built on the device with the target (no host work per target).
  kGrid,
  // The tree of boxes of the CPU backend (kernels/search/point_tree_backends.h), built by the
  // host for each target and uploaded: on a CPU device the host is the device's own processor,
  // and there the tree searches faster than the grid (measured on lavapipe: bunny pair
  // 309 -> 180 ms).
  kTree,
};
template <>
struct EnumNames<DeviceNearestStructure> {
  static constexpr const char* kWhat = "device nearest-search structure";
  static constexpr NamedValue<DeviceNearestStructure> kTable[] = {
      {DeviceNearestStructure::kAuto, "auto"},
      {DeviceNearestStructure::kGrid, "grid"},
      {DeviceNearestStructure::kTree, "tree"}};
};

// Whether IcpTerm's nearest search (ICP's correspondences) walks the grid's tree of boxes
// rather than its cells on this context with `structure`: always on the CPU backend, on Vulkan
// as DeviceNearestStructure says. There the cells of a grid that serves only that search are
// never built, so their size does not matter.
bool NearestSearchWalksTree(const Context& context,
                            DeviceNearestStructure structure = DeviceNearestStructure::kAuto);

}  // namespace vkslam
