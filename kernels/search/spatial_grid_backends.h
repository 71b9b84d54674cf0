// Internal: the storage of a PointGrid on each backend, the grid build both backends run, and
// the search entry points (record into a caller's CommandStream / run on the CPU) that ICP
// chains with its residual kernels in one submit.
//
// Table layout (identical on both backends):
//   slots[S]        ivec4 (cell x, y, z, owner): owner = lowest point index of the cell, or
//                   kGridNoOwner (-1) for an empty slot (then x y z are 0). S a power of two.
//   starts[S + 1]   uint: slot h's points are positions starts[h] .. starts[h + 1] - 1.
//   order[N]        uint: the target index at each position.
//   sorted[N]       vec4 (x, y, z, 1): the target point at each position.
//   point_slots[N]  uvec2 (slot, rank in the cell) per target index.
// The Vulkan starts live in the first words of the `scan` buffer (the scan's block sums follow).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "vkslam/engine/vulkan/command_stream.h"
#include "vkslam/engine/vulkan/device_buffer.h"
#include "vkslam/engine/vulkan/vulkan_device.h"
#include "vkslam/kernels/core/dispatch_internal.h"
#include "vkslam/kernels/search/correspondences.h"
#include "vkslam/kernels/search/point_tree_backends.h"
#include "vkslam/kernels/search/spatial_grid.h"
#include "vkslam/shaders/common/glsl_cpp.h"

namespace vkslam {
namespace shader {
#include "vkslam/shaders/common/spatial_grid_layout.h"
static_assert(kSearchNearest == int(CorrespondenceMode::kNearest) &&
              kSearchNormalShooting == int(CorrespondenceMode::kNormalShooting) &&
              kSearchCompatible == int(CorrespondenceMode::kCompatible));
static_assert(sizeof(GridBuildPush) == 32 && offsetof(GridBuildPush, cell) == 16);
static_assert(sizeof(VoxelPush) == 48 && offsetof(VoxelPush, intensity) == 32);
static_assert(sizeof(ScanPush) == 16);
static_assert(sizeof(SearchPush) == 96 && offsetof(SearchPush, size) == 48 &&
              offsetof(SearchPush, cell) == 64 && offsetof(SearchPush, limits) == 80);
static_assert(sizeof(NearestPush) == 128 && offsetof(NearestPush, size) == 96 &&
              offsetof(NearestPush, cell) == 112);
static_assert(sizeof(QueueGroupsPush) == 16);
static_assert(sizeof(ivec4) == 16 && sizeof(vec4) == 16 && sizeof(uvec2) == 8);
}  // namespace shader
namespace internal {

// The device buffers of one grid build (owned by a PointGrid, or workspaces of a voxel call).
struct DeviceGridBuffers {
  engine::DeviceBuffer* points = nullptr;       // vec4 xyz1 [N], uploaded by the caller
  engine::DeviceBuffer* slots = nullptr;        // ivec4 [S]
  engine::DeviceBuffer* scan = nullptr;         // uint [GridScanWords(S + 1)]
  engine::DeviceBuffer* point_slots = nullptr;  // uvec2 [N]
  engine::DeviceBuffer* order = nullptr;        // uint [N]
  engine::DeviceBuffer* sorted = nullptr;       // vec4 [N]
  engine::DeviceBuffer* stats = nullptr;        // uint [4]: occupied cells
};

// Table slots for n points: the smallest power of two >= 2 n (at least 64).
uint32_t GridSlotsFor(size_t n);
// Words of a scan buffer for `count` words of data plus the block sums of every level.
size_t GridScanWords(size_t count, uint32_t block_words);
// Throws kInvalidArgument naming the first point with |p| * inv_cell >= 2^24.
void CheckGridCoordinates(const std::vector<Eigen::Vector3f>& points, float cell_size_m,
                          const char* what);

// 1-D kernels: as many invocations per group as an image kernel on this device.
engine::Workgroup GridWorkgroup(const engine::VulkanDevice& device);

// Records the build of a grid over the n points already uploaded (or to be uploaded earlier in
// `stream`) into buffers.points; with `stats_out` set, the occupied-cell count is downloaded
// there when the stream is submitted.
void RecordGridBuildVulkan(engine::VulkanDevice& device, engine::CommandStream& stream,
                           const DeviceGridBuffers& buffers, uint32_t n, uint32_t slots,
                           float cell_size_m, uint32_t* stats_out);
// Records an in-place exclusive scan of `count` words at the start of `scan`.
void RecordExclusiveScan(engine::VulkanDevice& device, engine::CommandStream& stream,
                         const engine::DeviceBuffer& scan, size_t count);

// The CPU grid: the same table, built serially in index order (so each cell's points are in
// increasing index order in `order` / `sorted`).
struct CpuGrid {
  std::vector<shader::ivec4> slots;
  std::vector<uint32_t> starts;
  std::vector<uint32_t> order;  // N + kGridColumnPadding entries (the padding 0): target index
                                // at each sorted position
  std::vector<Eigen::Vector4f> sorted;
  std::vector<shader::uvec2> point_slots;
  size_t occupied = 0;

  // The search layout (BuildSearchLayoutCpu; the correspondence searches only).
  // The occupied cells again in a table sized for them rather than for the points (a few per
  // cell, not two slots per point), so the CPU searches' probes stay in cache. Same hash.
  struct Cell {
    int32_t x, y, z;
    uint32_t begin, end;  // positions in sorted / order; end == 0: an empty entry
  };
  std::vector<Cell> cells;
  uint32_t cell_mask = 0;
  // sorted's coordinates as columns (N + kGridColumnPadding entries, padded with +inf), for
  // searches that test four at a time.
  std::vector<float> sorted_x, sorted_y, sorted_z;
};
constexpr size_t kGridColumnPadding = 3;
void BuildGridCpu(const std::vector<Eigen::Vector3f>& points, float cell_size_m, int threads,
                  CpuGrid* grid);
// The search layout of a grid BuildGridCpu built.
void BuildSearchLayoutCpu(CpuGrid* grid);

}  // namespace internal

struct PointGrid::Storage {
  PointCloud target;
  Backend backend = Backend::kCpu;
  float cell_size_m = 0.f;
  uint32_t slot_count = 0;
  size_t occupied = 0;
  // The cells and the nearest search's tree, each built by the first call that needs it
  // (CellsCpu / CellsVulkan, NearestTreeCpu / NearestTreeVulkan), the host's part on
  // cpu_threads: a grid that serves only nearest searches walking the tree (ICP's on the CPU
  // backend and on a CPU device) never builds its cells, one that serves only k-NN searches
  // (normals, covariances) never builds the tree.
  int cpu_threads = 1;
  mutable std::once_flag cells_once, tree_once;
  mutable internal::CpuGrid cpu;
  mutable internal::PointTree tree;
  std::vector<Eigen::Vector4f> normals;  // vec4 (n, 0), empty without normals
  std::vector<float> intensities;        // MatchingIntensities(target), both backends
  // Vulkan backend: points, normals and intensities uploaded with the grid, the cells' buffers
  // (slots .. stats, boxes) made by CellsVulkan.
  engine::VulkanDevice* device = nullptr;
  std::unique_ptr<engine::DeviceBuffer> points, slots, scan, point_slots, order, sorted, stats;
  std::unique_ptr<engine::DeviceBuffer> normals_buffer;      // vec4, null without normals
  std::unique_ptr<engine::DeviceBuffer> intensities_buffer;  // float, null without intensities
  std::unique_ptr<engine::DeviceBuffer> boxes;  // grid_cell_boxes.comp's (2 vec4 per position)
  // A CPU device's nearest search tree (leaves of kDeviceTreeLeaf points), built on the host
  // by the first nearest search and packed as correspondence_nearest_tree.comp reads it
  // (NearestTreeVulkan).
  struct DeviceTree {
    std::unique_ptr<engine::DeviceBuffer> nodes, places, leaves, leaf_of, columns;
    uint32_t node_count = 0;
  };
  mutable std::once_flag device_tree_once;
  mutable DeviceTree device_tree;

  internal::DeviceGridBuffers buffers() const {
    return {points.get(), slots.get(), scan.get(), point_slots.get(), order.get(),
            sorted.get(), stats.get()};
  }
};

namespace internal {

// Uploads a Vulkan grid's target points (and normals, intensities) when the grid is made.
void UploadPointGridVulkan(engine::VulkanDevice& device, PointGrid::Storage* storage);

// A CPU grid's cells and its tree over the target points for nearest searches, each built on
// first use (safe to call from several threads).
const CpuGrid& CellsCpu(const PointGrid& grid);
const PointTree& NearestTreeCpu(const PointGrid& grid);
// The device grid's cells, built on first use; the tree of a CPU device's nearest search, built
// on the host and uploaded on first use. Both return the grid's storage / tree (safe to call
// from several threads).
const PointGrid::Storage& CellsVulkan(const PointGrid& grid);
const PointGrid::Storage::DeviceTree& NearestTreeVulkan(const PointGrid& grid);

// The grid's target points (vec4 xyz1, target index order) and normals (vec4 (n, 0), null
// without normals) on the device, for kernels chained after a search.
const engine::DeviceBuffer& GridTargetPointsVulkan(const PointGrid& grid);
const engine::DeviceBuffer* GridTargetNormalsVulkan(const PointGrid& grid);

// Records the search into `stream`: source points are read from `source_points` (vec4 xyz1,
// count entries), `source_normals` (vec4, may be null unless the mode needs them) and
// `source_intensities` (float, may be null), transformed by T_target_source inside the shader;
// writes int32 target index (-1 none) into out_index[count] and float distance2 into
// out_distance2[count]. Options must have been validated (ValidateCorrespondenceOptions).
void RecordCorrespondencesVulkan(engine::CommandStream& stream, const PointGrid& grid,
                                 const engine::DeviceBuffer& source_points,
                                 const engine::DeviceBuffer* source_normals, uint32_t count,
                                 const Eigen::Matrix4f& T_target_source,
                                 const CorrespondenceOptions& options,
                                 const engine::DeviceBuffer& out_index,
                                 const engine::DeviceBuffer& out_distance2,
                                 const engine::DeviceBuffer* source_intensities = nullptr);
// What ICP's last nearest-mode search over the same grid, source and radius leaves to the next
// one on the CPU (results are those of a cold search; only the work differs):
//   previous_index     its answers (-1 none), a warm start that bounds the search at once;
//   previous_others2   per query, a lower bound of the squared distance from the last query
//                      position (T_previous p) to every target point but the answer, or 0:
//                      where the query has moved less than the margin this leaves, the answer
//                      is certainly unchanged and the query is not searched;
//   out_others2        where this search writes its own bounds (may alias previous_others2).
// previous_others2 / out_others2 may be null.
struct NearestWarmStart {
  const int32_t* previous_index = nullptr;
  const float* previous_others2 = nullptr;
  Eigen::Matrix4f T_previous = Eigen::Matrix4f::Identity();
  float* out_others2 = nullptr;
};
// The Vulkan nearest search of ICP (correspondence_nearest.comp) with the same warm start, on
// the device: `pairs` / `others2` (count entries each) hold the last search's answers and bounds
// when `warm`, and receive this one's; T_previous is the last search's pose. `queue` holds
// NearestQueueWords(count) words: two counts, the queued queries, the queued search's
// indirect workgroup counts. It walks the structure NearestWalksTreeVulkan picks.
inline size_t NearestQueueWords(size_t count) { return count + 5; }
void RecordNearestVulkan(engine::CommandStream& stream, const PointGrid& grid,
                         const engine::DeviceBuffer& source_points, uint32_t count,
                         const Eigen::Matrix4f& T_target_source, const Eigen::Matrix4f& T_previous,
                         float radius_m, bool warm, DeviceNearestStructure structure,
                         const engine::DeviceBuffer& pairs, const engine::DeviceBuffer& distance2,
                         const engine::DeviceBuffer& others2, const engine::DeviceBuffer& queue);
// Whether the Vulkan nearest search on `device` walks the tree: kTree, or kAuto on a CPU device.
bool NearestWalksTreeVulkan(const engine::VulkanDevice& device, DeviceNearestStructure structure);
// The CPU twin; source_normals / source_intensities may be null (as above).
void FindCorrespondencesCpu(const PointGrid& grid, const Eigen::Vector4f* source_points,
                            const Eigen::Vector4f* source_normals, size_t count,
                            const Eigen::Matrix4f& T_target_source,
                            const CorrespondenceOptions& options, int threads,
                            int32_t* out_index, float* out_distance2,
                            const float* source_intensities = nullptr,
                            const NearestWarmStart* warm = nullptr);

// k nearest within radius_m: queries vec4 (xyz, any w); results count * k (int32 / float).
// k and radius_m must have been validated (ValidateKNearest).
void RecordKNearestVulkan(engine::CommandStream& stream, const PointGrid& grid,
                          const engine::DeviceBuffer& queries, uint32_t count, int k,
                          float radius_m, const engine::DeviceBuffer& out_index,
                          const engine::DeviceBuffer& out_distance2);
void FindKNearestCpu(const PointGrid& grid, const Eigen::Vector4f* queries, size_t count, int k,
                     float radius_m, int threads, int32_t* out_index, float* out_distance2);

// Throw kInvalidArgument as FindCorrespondences / FindKNearest do for bad options.
void ValidateCorrespondenceOptions(const PointGrid& grid, const CorrespondenceOptions& options);
void ValidateKNearest(const PointGrid& grid, int k, float radius_m);

// VoxelDownsample's validated inputs (kernels/points/voxel_downsample.h) and its two backends, which
// fill out's points and the attributes the input has.
struct VoxelInputs {
  const PointCloud* cloud = nullptr;
  float voxel_size_m = 0.f;
  float intensity_low = 0.f;    // lowest input intensity
  float intensity_range = 1.f;  // highest - lowest (> 0)
};
shader::VoxelPush MakeVoxelPush(const VoxelInputs& in, uint32_t slots);
void VoxelDownsampleCpu(const VoxelInputs& in, int threads, PointCloud* out);
void VoxelDownsampleVulkan(engine::VulkanDevice& device, const VoxelInputs& in, PointCloud* out);

}  // namespace internal
}  // namespace vkslam
