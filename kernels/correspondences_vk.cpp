// Vulkan searches on a PointGrid's device buffers: correspondence_search.comp and
// correspondence_knn.comp, recorded into the caller's stream.
#include <cmath>

#include "vkslam/engine/error.h"
#include "vkslam/kernels/spatial_grid_backends.h"

namespace vkslam {
namespace {

using engine::Access;

constexpr int kFlagTargetNormals = 1, kFlagTargetIntensities = 2, kFlagSourceNormals = 4,
              kFlagSourceIntensities = 8;  // kSearch* in spatial_grid.glsl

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
  const PointGrid::Storage& s = grid.storage();
  engine::VulkanDevice& device = *s.device;
  const engine::Workgroup wg = GridWorkgroup(device);
  const engine::ComputeKernel& search =
      device.Kernel("correspondence_search", 11, sizeof(shader::SearchPush), wg);
  shader::SearchPush push{};
  SetTransformRows(T_target_source, &push);
  int flags = 0;
  if (s.normals_buffer) flags |= kFlagTargetNormals;
  if (s.intensities_buffer) flags |= kFlagTargetIntensities;
  if (source_normals != nullptr) flags |= kFlagSourceNormals;
  if (source_intensities != nullptr) flags |= kFlagSourceIntensities;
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
  const GridGroups g = GridGroupsFor(count, wg.x);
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
                   {&out_distance2, Access::kWrite}},
                  push, g.x, g.y);
}

void RecordKNearestVulkan(engine::CommandStream& stream, const PointGrid& grid,
                          const engine::DeviceBuffer& queries, uint32_t count, int k,
                          float radius_m, const engine::DeviceBuffer& out_index,
                          const engine::DeviceBuffer& out_distance2) {
  const PointGrid::Storage& s = grid.storage();
  engine::VulkanDevice& device = *s.device;
  const engine::Workgroup wg = GridWorkgroup(device);
  const engine::ComputeKernel& knn =
      device.Kernel("correspondence_knn", 7, sizeof(shader::SearchPush), wg);
  shader::SearchPush push{};
  push.size = shader::ivec4(int(count), int(s.slot_count), k, 0);
  push.cell = shader::vec4(1.0f / s.cell_size_m, s.cell_size_m, radius_m, radius_m * radius_m);
  const GridGroups g = GridGroupsFor(count, wg.x);
  stream.Dispatch(knn,
                  {{s.slots.get(), Access::kRead},
                   {s.scan.get(), Access::kRead},
                   {s.order.get(), Access::kRead},
                   {s.sorted.get(), Access::kRead},
                   {&queries, Access::kRead},
                   {&out_index, Access::kWrite},
                   {&out_distance2, Access::kWrite}},
                  push, g.x, g.y);
}

}  // namespace vkslam
