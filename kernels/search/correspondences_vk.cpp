// Vulkan searches on a PointGrid's device buffers: correspondence_search.comp,
// correspondence_knn.comp and ICP's correspondence_nearest(_tree).comp, recorded into the
// caller's stream.
#include <algorithm>
#include <cmath>

#include "vkslam/engine/error.h"
#include "vkslam/kernels/core/shader_packing_internal.h"
#include "vkslam/kernels/search/spatial_grid_backends.h"

namespace vkslam {
namespace internal {
namespace {

using engine::Access;

// Stands in for an absent optional buffer (a binding always needs one).
const engine::DeviceBuffer& Placeholder(engine::VulkanDevice& device) {
  return device.Workspace("spatial_grid.placeholder", 16);
}

}  // namespace

void RecordCorrespondencesVulkan(engine::CommandStream& stream, const PointGrid& grid,
                                 const engine::DeviceBuffer& source_points,
                                 const engine::DeviceBuffer* source_normals, uint32_t count,
                                 const Eigen::Matrix4f& T_target_source,
                                 const CorrespondenceOptions& options,
                                 const engine::DeviceBuffer& out_index,
                                 const engine::DeviceBuffer& out_distance2,
                                 const engine::DeviceBuffer* source_intensities) {
  const PointGrid::Storage& s = CellsVulkan(grid);
  engine::VulkanDevice& device = *s.device;
  const engine::Workgroup wg = GridWorkgroup(device);
  const engine::ComputeKernel& search =
      device.Kernel(engine::ShaderId::kCorrespondenceSearch, 12, sizeof(shader::SearchPush), wg);
  shader::SearchPush push{};
  push.T_target_source = internal::PackSe3Rows(T_target_source);
  int flags = 0;
  if (s.normals_buffer) flags |= shader::kSearchTargetNormals;
  if (s.intensities_buffer) flags |= shader::kSearchTargetIntensities;
  if (source_normals != nullptr) flags |= shader::kSearchSourceNormals;
  if (source_intensities != nullptr) flags |= shader::kSearchSourceIntensities;
  push.size = shader::ivec4(int(count), int(s.slot_count), int(options.mode), flags);
  const float radius = options.max_distance_m;
  push.cell = shader::vec4(1.0f / s.cell_size_m, s.cell_size_m, radius, radius * radius);
  push.limits = shader::vec4(std::cos(options.max_normal_angle_deg * float(M_PI) / 180.f),
                             std::isinf(options.max_intensity_difference)
                                 ? -1.f
                                 : options.max_intensity_difference,
                             0.f, 0.f);
  const engine::DeviceBuffer& none = Placeholder(device);
  const engine::DeviceBuffer* tn = s.normals_buffer ? s.normals_buffer.get() : &none;
  const engine::DeviceBuffer* ti = s.intensities_buffer ? s.intensities_buffer.get() : &none;
  const engine::DeviceBuffer* sn = source_normals != nullptr ? source_normals : &none;
  const engine::DeviceBuffer* si = source_intensities != nullptr ? source_intensities : &none;
  const FoldedGroups g = FoldedGroupsFor(count, wg.x);
  stream.Dispatch(search,
                  {{s.slots.get(), Access::kRead},
                   {s.scan.get(), Access::kRead},
                   {s.order.get(), Access::kRead},
                   {s.sorted.get(), Access::kRead},
                   {tn, Access::kRead},
                   {ti, Access::kRead},
                   {&source_points, Access::kRead},
                   {sn, Access::kRead},
                   {si, Access::kRead},
                   {&out_index, Access::kWrite},
                   {&out_distance2, Access::kWrite},
                   {s.boxes.get(), Access::kRead}},
                  push, g.x, g.y);
}

void RecordNearestVulkan(engine::CommandStream& stream, const PointGrid& grid,
                         const engine::DeviceBuffer& source_points, uint32_t count,
                         const Eigen::Matrix4f& T_target_source, const Eigen::Matrix4f& T_previous,
                         float radius_m, bool warm, DeviceNearestStructure walk,
                         const engine::DeviceBuffer& pairs, const engine::DeviceBuffer& distance2,
                         const engine::DeviceBuffer& others2, const engine::DeviceBuffer& queue) {
  const PointGrid::Storage& s = grid.storage();
  engine::VulkanDevice& device = *s.device;
  const engine::Workgroup wg = GridWorkgroup(device);
  // The host-built tree where the device is the host's processor, the device-built grid else.
  const bool on_tree = NearestWalksTreeVulkan(device, walk);
  const engine::ComputeKernel& nearest =
      device.Kernel(on_tree ? engine::ShaderId::kCorrespondenceNearestTree
                            : engine::ShaderId::kCorrespondenceNearest,
                    11, sizeof(shader::NearestPush), wg);
  shader::NearestPush push{};
  push.T_target_source = internal::PackSe3Rows(T_target_source);
  push.motion = internal::PackSe3Rows(Eigen::Matrix4f(T_target_source - T_previous));
  push.cell = shader::vec4(1.0f / s.cell_size_m, s.cell_size_m, radius_m, radius_m * radius_m);
  const FoldedGroups g = FoldedGroupsFor(count, wg.x);
  // Bindings 0-4: the structure searched (the shaders' headers); the rest are shared.
  const engine::DeviceBuffer* structure[5];
  int structure_size = 0;
  if (on_tree) {
    const PointGrid::Storage::DeviceTree& tree = NearestTreeVulkan(grid);
    structure_size = int(tree.node_count);
    const engine::DeviceBuffer* t[5] = {tree.nodes.get(), tree.places.get(), tree.leaves.get(),
                                        tree.leaf_of.get(), tree.columns.get()};
    std::copy(t, t + 5, structure);
  } else {
    CellsVulkan(grid);
    structure_size = int(s.slot_count);
    const engine::DeviceBuffer* c[5] = {s.slots.get(), s.scan.get(), s.order.get(),
                                        s.sorted.get(), s.boxes.get()};
    std::copy(c, c + 5, structure);
  }
  if (queue.bytes() < NearestQueueWords(count) * 4) {
    throw Error(Error::Category::kInvalidArgument,
                "nearest search: queue buffer '" + queue.what() + "' of " +
                    std::to_string(queue.bytes()) + " bytes, " +
                    std::to_string(NearestQueueWords(count) * 4) + " needed");
  }
  // The search over every query (cold) or over the queued ones (an indirect dispatch).
  auto search = [&](int phase) {
    push.size = shader::ivec4(int(count), structure_size, phase, 0);
    const std::initializer_list<engine::BufferAccess> buffers = {
        {structure[0], Access::kRead},   {structure[1], Access::kRead},
        {structure[2], Access::kRead},   {structure[3], Access::kRead},
        {structure[4], Access::kRead},   {s.points.get(), Access::kRead},
        {&source_points, Access::kRead}, {&pairs, Access::kReadWrite},
        {&distance2, Access::kWrite},    {&others2, Access::kReadWrite},
        {&queue, Access::kRead}};
    if (phase == shader::kNearestSearchAll) {
      stream.Dispatch(nearest, buffers, push, g.x, g.y);
    } else {
      stream.DispatchIndirect(nearest, buffers, push, queue, (size_t(count) + 2) * 4);
    }
  };
  if (!warm) {
    search(shader::kNearestSearchAll);
    return;
  }
  // Certify, size the queued search's groups on the device, search only the queued queries.
  const engine::ComputeKernel& certify =
      device.Kernel(engine::ShaderId::kCorrespondenceNearestCertify, 6, sizeof(shader::NearestPush), wg);
  const engine::ComputeKernel& queue_groups = device.Kernel(
      engine::ShaderId::kNearestQueueGroups, 1, sizeof(shader::QueueGroupsPush), engine::Workgroup{1, 1, 1});
  const uint32_t empty[2] = {0, 0};
  stream.Upload(queue, empty, sizeof(empty));
  push.size = shader::ivec4(int(count), structure_size, 0, 0);
  stream.Dispatch(certify,
                  {{s.points.get(), Access::kRead},
                   {&source_points, Access::kRead},
                   {&pairs, Access::kReadWrite},
                   {&distance2, Access::kWrite},
                   {&others2, Access::kReadWrite},
                   {&queue, Access::kReadWrite}},
                  push, g.x, g.y);
  shader::QueueGroupsPush groups_push{};
  groups_push.size = shader::ivec4(int(count), int(wg.x), int(kMaxFoldedGroupsX), 0);
  stream.Dispatch(queue_groups, {{&queue, Access::kReadWrite}}, groups_push, 1);
  search(shader::kNearestSearchQueued);
}

void RecordKNearestVulkan(engine::CommandStream& stream, const PointGrid& grid,
                          const engine::DeviceBuffer& queries, uint32_t count, int k,
                          float radius_m, const engine::DeviceBuffer& out_index,
                          const engine::DeviceBuffer& out_distance2) {
  const PointGrid::Storage& s = CellsVulkan(grid);
  engine::VulkanDevice& device = *s.device;
  const engine::Workgroup wg = GridWorkgroup(device);
  const engine::ComputeKernel& knn =
      device.Kernel(engine::ShaderId::kCorrespondenceKnn, 8, sizeof(shader::SearchPush), wg);
  shader::SearchPush push{};
  push.size = shader::ivec4(int(count), int(s.slot_count), k, 0);
  push.cell = shader::vec4(1.0f / s.cell_size_m, s.cell_size_m, radius_m, radius_m * radius_m);
  const FoldedGroups g = FoldedGroupsFor(count, wg.x);
  stream.Dispatch(knn,
                  {{s.slots.get(), Access::kRead},
                   {s.scan.get(), Access::kRead},
                   {s.order.get(), Access::kRead},
                   {s.sorted.get(), Access::kRead},
                   {&queries, Access::kRead},
                   {&out_index, Access::kWrite},
                   {&out_distance2, Access::kWrite},
                   {s.boxes.get(), Access::kRead}},
                  push, g.x, g.y);
}

}  // namespace internal
}  // namespace vkslam
