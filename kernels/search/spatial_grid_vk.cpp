// Vulkan grid build (grid_clear, grid_insert, scan_blocks / scan_add, grid_scatter), recorded
// into one stream. PointGrid's Vulkan storage uploads the target with the grid; its cells are
// built in one submit by the first search that walks them (CellsVulkan), and a CPU device's
// nearest search tree is built on the host and uploaded by the first nearest search
// (NearestTreeVulkan).
#include <algorithm>
#include <cstring>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/kernels/search/spatial_grid_backends.h"

namespace vkslam {
namespace internal {
namespace {

using engine::Access;
using engine::DeviceBuffer;

constexpr uint32_t kScanItems = 8;  // words per invocation in scan_blocks.comp

uint32_t ScanBlockWords(const engine::Workgroup& wg) { return wg.x * kScanItems; }

std::unique_ptr<DeviceBuffer> MakeBuffer(engine::VulkanDevice& device, size_t bytes,
                                         const char* what) {
  return std::make_unique<DeviceBuffer>(device, std::max<size_t>(bytes, 16), what);
}

}  // namespace

engine::Workgroup GridWorkgroup(const engine::VulkanDevice& device) {
  const engine::Workgroup image = device.ImageWorkgroup();
  // scan_blocks.comp holds one word per invocation in a 256-entry shared array.
  return {std::min<uint32_t>(image.x * image.y, 256), 1, 1};
}

void RecordExclusiveScan(engine::VulkanDevice& device, engine::CommandStream& stream,
                         const DeviceBuffer& scan, size_t count) {
  const engine::Workgroup wg = GridWorkgroup(device);
  const uint32_t block = ScanBlockWords(wg);
  const engine::ComputeKernel& blocks =
      device.Kernel(engine::ShaderId::kScanBlocks, 1, sizeof(shader::ScanPush), wg);
  const engine::ComputeKernel& add = device.Kernel(engine::ShaderId::kScanAdd, 1, sizeof(shader::ScanPush), wg);
  // Levels: data at `offset`, `count` words; block sums right after the data.
  struct Level {
    size_t offset, count, sums, blocks;
  };
  std::vector<Level> levels;
  size_t offset = 0;
  for (size_t n = count;;) {
    const size_t blocks_n = (n + block - 1) / block;
    levels.push_back({offset, n, offset + n, blocks_n});
    if (blocks_n <= 1) break;
    offset += n;
    n = blocks_n;
  }
  if ((levels.back().sums + 1) * 4 > scan.bytes()) {
    throw Error(Error::Category::kDevice, "spatial grid: scan buffer too small (internal)");
  }
  for (const Level& l : levels) {
    shader::ScanPush push{};
    push.range = shader::ivec4(int(l.count), int(l.offset), int(l.sums), int(block));
    const FoldedGroups g = FoldedGroupsFor(l.blocks, 1);
    stream.Dispatch(blocks, {{&scan, Access::kReadWrite}}, push, g.x, g.y);
  }
  for (size_t i = levels.size() - 1; i-- > 0;) {
    const Level& l = levels[i];
    shader::ScanPush push{};
    push.range = shader::ivec4(int(l.count), int(l.offset), int(l.sums), int(block));
    const FoldedGroups g = FoldedGroupsFor(l.count, wg.x);
    stream.Dispatch(add, {{&scan, Access::kReadWrite}}, push, g.x, g.y);
  }
}

void RecordGridBuildVulkan(engine::VulkanDevice& device, engine::CommandStream& stream,
                           const DeviceGridBuffers& b, uint32_t n, uint32_t slots,
                           float cell_size_m, uint32_t* stats_out) {
  const engine::Workgroup wg = GridWorkgroup(device);
  const uint32_t bytes = sizeof(shader::GridBuildPush);
  const engine::ComputeKernel& clear = device.Kernel(engine::ShaderId::kGridClear, 3, bytes, wg);
  const engine::ComputeKernel& insert = device.Kernel(engine::ShaderId::kGridInsert, 5, bytes, wg);
  const engine::ComputeKernel& scatter = device.Kernel(engine::ShaderId::kGridScatter, 5, bytes, wg);
  shader::GridBuildPush push{};
  push.size = shader::ivec4(int(n), int(slots), 0, 0);
  push.cell = shader::vec4(1.0f / cell_size_m, cell_size_m, 0.f, 0.f);
  const FoldedGroups over_slots = FoldedGroupsFor(size_t(slots) + 1, wg.x);
  const FoldedGroups over_points = FoldedGroupsFor(n, wg.x);
  stream.Dispatch(clear,
                  {{b.slots, Access::kWrite}, {b.scan, Access::kWrite}, {b.stats, Access::kWrite}},
                  push, over_slots.x, over_slots.y);
  stream.Dispatch(insert,
                  {{b.points, Access::kRead},
                   {b.slots, Access::kReadWrite},
                   {b.scan, Access::kReadWrite},
                   {b.point_slots, Access::kWrite},
                   {b.stats, Access::kReadWrite}},
                  push, over_points.x, over_points.y);
  RecordExclusiveScan(device, stream, *b.scan, size_t(slots) + 1);
  stream.Dispatch(scatter,
                  {{b.points, Access::kRead},
                   {b.point_slots, Access::kRead},
                   {b.scan, Access::kRead},
                   {b.order, Access::kWrite},
                   {b.sorted, Access::kWrite}},
                  push, over_points.x, over_points.y);
  if (stats_out != nullptr) stream.Download(*b.stats, stats_out, sizeof(uint32_t));
}

void UploadPointGridVulkan(engine::VulkanDevice& device, PointGrid::Storage* storage) {
  PointGrid::Storage& s = *storage;
  const PointCloud& target = s.target;
  const size_t n = target.size();
  s.points = MakeBuffer(device, n * 16, "point grid target points");
  std::vector<Eigen::Vector4f> staging(n);
  for (size_t i = 0; i < n; ++i) staging[i] << target.points[i], 1.f;
  engine::CommandStream stream(device);
  stream.Upload(*s.points, staging.data(), n * 16);
  if (target.has_normals()) {
    s.normals_buffer = MakeBuffer(device, n * 16, "point grid target normals");
    for (size_t i = 0; i < n; ++i) staging[i] << target.normals[i], 0.f;
    stream.Upload(*s.normals_buffer, staging.data(), n * 16);
  }
  if (!s.intensities.empty()) {
    s.intensities_buffer = MakeBuffer(device, n * 4, "point grid target intensities");
    stream.Upload(*s.intensities_buffer, s.intensities.data(), n * 4);
  }
  stream.Submit();
}

const PointGrid::Storage& CellsVulkan(const PointGrid& grid) {
  // Built once on first use, as CpuGrid is: the grid is const to its users, not its cells.
  PointGrid::Storage& s = const_cast<PointGrid::Storage&>(grid.storage());
  std::call_once(s.cells_once, [&] {
    engine::VulkanDevice& device = *s.device;
    const size_t n = s.target.size();
    const uint32_t block = ScanBlockWords(GridWorkgroup(device));
    s.slots = MakeBuffer(device, size_t(s.slot_count) * 16, "point grid hash table");
    s.scan = MakeBuffer(device, GridScanWords(size_t(s.slot_count) + 1, block) * 4,
                        "point grid cell starts");
    s.point_slots = MakeBuffer(device, n * 8, "point grid point slots");
    s.order = MakeBuffer(device, n * 4, "point grid order");
    s.sorted = MakeBuffer(device, n * 16, "point grid sorted points");
    s.stats = MakeBuffer(device, 16, "point grid stats");
    engine::CommandStream stream(device);
    uint32_t occupied = 0;
    RecordGridBuildVulkan(device, stream, s.buffers(), uint32_t(n), s.slot_count, s.cell_size_m,
                          &occupied);
    s.boxes = MakeBuffer(device, n * 32, "point grid cell boxes");
    const engine::Workgroup wg = GridWorkgroup(device);
    const engine::ComputeKernel& boxes =
        device.Kernel(engine::ShaderId::kGridCellBoxes, 4, sizeof(shader::GridBuildPush), wg);
    shader::GridBuildPush push{};
    push.size = shader::ivec4(int(n), int(s.slot_count), 0, 0);
    push.cell = shader::vec4(1.0f / s.cell_size_m, s.cell_size_m, 0.f, 0.f);
    const FoldedGroups over_slots = FoldedGroupsFor(s.slot_count, wg.x);
    stream.Dispatch(boxes,
                    {{s.slots.get(), Access::kRead},
                     {s.scan.get(), Access::kRead},
                     {s.sorted.get(), Access::kRead},
                     {s.boxes.get(), Access::kWrite}},
                    push, over_slots.x, over_slots.y);
    stream.Submit();
    s.occupied = occupied;
  });
  return s;
}

const engine::DeviceBuffer& GridTargetPointsVulkan(const PointGrid& grid) {
  return *grid.storage().points;
}

const engine::DeviceBuffer* GridTargetNormalsVulkan(const PointGrid& grid) {
  return grid.storage().normals_buffer.get();
}

const PointGrid::Storage::DeviceTree& NearestTreeVulkan(const PointGrid& grid) {
  const PointGrid::Storage& s = grid.storage();
  std::call_once(s.device_tree_once, [&] {
    PointTree tree;
    BuildPointTree(s.target.points, 1, &tree, shader::kDeviceTreeLeaf);
    engine::VulkanDevice& device = *s.device;
    const auto bits = [](uint32_t u) {
      float f;
      std::memcpy(&f, &u, 4);
      return f;
    };
    // Layouts: correspondence_nearest_tree.comp's bindings 0 .. 4.
    std::vector<Eigen::Vector4f> nodes(std::max<size_t>(1, 4 * tree.nodes.size()),
                                       Eigen::Vector4f::Zero());
    for (size_t n = 0; n < tree.nodes.size(); ++n) {
      const PointTree::Node& nd = tree.nodes[n];
      const float w[4] = {bits(nd.child[1]), bits(nd.size[0]), bits(nd.size[1]),
                          bits(nd.first[0])};
      for (int c = 0; c < 2; ++c) {
        nodes[4 * n + 2 * c] << nd.lo[c][0], nd.lo[c][1], nd.lo[c][2], w[2 * c];
        nodes[4 * n + 2 * c + 1] << nd.hi[c][0], nd.hi[c][1], nd.hi[c][2], w[2 * c + 1];
      }
    }
    std::vector<Eigen::Vector4f> places(2 * (tree.places.size() + tree.leaves.size()));
    const auto place = [&](size_t at, const PointTree::Place& pl) {
      places[2 * at] << pl.lo[0], pl.lo[1], pl.lo[2], bits(pl.parent);
      places[2 * at + 1] << pl.hi[0], pl.hi[1], pl.hi[2], bits(pl.side);
    };
    for (size_t m = 0; m < tree.places.size(); ++m) place(m, tree.places[m]);
    std::vector<shader::uvec2> leaves(tree.leaves.size());
    for (size_t l = 0; l < tree.leaves.size(); ++l) {
      place(tree.places.size() + l, tree.leaves[l].place);
      leaves[l] = shader::uvec2(tree.leaves[l].begin, tree.leaves[l].count);
    }
    const size_t n = s.target.size();
    std::vector<Eigen::Vector4f> columns(n);
    for (size_t k = 0; k < n; ++k) {
      columns[k] << tree.xs[k], tree.ys[k], tree.zs[k], bits(tree.order[k]);
    }
    PointGrid::Storage::DeviceTree& d = s.device_tree;
    d.node_count = uint32_t(tree.nodes.size());
    d.nodes = MakeBuffer(device, nodes.size() * 16, "point tree nodes");
    d.places = MakeBuffer(device, places.size() * 16, "point tree cells");
    d.leaves = MakeBuffer(device, leaves.size() * 8, "point tree leaves");
    d.leaf_of = MakeBuffer(device, n * 4, "point tree leaf of each point");
    d.columns = MakeBuffer(device, n * 16, "point tree points");
    engine::CommandStream stream(device);
    stream.Upload(*d.nodes, nodes.data(), nodes.size() * 16);
    stream.Upload(*d.places, places.data(), places.size() * 16);
    stream.Upload(*d.leaves, leaves.data(), leaves.size() * 8);
    stream.Upload(*d.leaf_of, tree.leaf_of.data(), n * 4);
    stream.Upload(*d.columns, columns.data(), n * 16);
    stream.Submit();
  });
  return s.device_tree;
}

}  // namespace internal
}  // namespace vkslam
