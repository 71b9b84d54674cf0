// Vulkan VoxelDownsample: upload, grid build (kernels/search/spatial_grid_vk.cpp), owner flags and
// their exclusive scan (the voxel numbers), the per-voxel reduction, downloads: one submit.
// The voxel count is known only after the submit, so the output buffers are sized for one voxel
// per point and the downloads copy the first `count` entries.
#include <algorithm>
#include <cstring>

#include "vkslam/engine/error.h"
#include "vkslam/kernels/search/spatial_grid_backends.h"

namespace vkslam {
namespace internal {
namespace {

using engine::Access;
using engine::DeviceBuffer;

std::vector<Eigen::Vector4f> Packed(const std::vector<Eigen::Vector3f>& v, float w) {
  std::vector<Eigen::Vector4f> out(v.size());
  for (size_t i = 0; i < v.size(); ++i) out[i] << v[i], w;
  return out;
}

}  // namespace

void VoxelDownsampleVulkan(engine::VulkanDevice& device, const VoxelInputs& in, PointCloud* out) {
  const PointCloud& c = *in.cloud;
  const size_t n = c.size();
  const uint32_t slots = GridSlotsFor(n);
  const engine::Workgroup wg = GridWorkgroup(device);
  const uint32_t block = wg.x * 8;
  auto space = [&device](const char* name, size_t bytes) -> DeviceBuffer& {
    return device.Workspace(name, std::max<size_t>(bytes, 16));
  };
  DeviceGridBuffers grid;
  grid.points = &space("voxel.points", n * 16);
  grid.slots = &space("voxel.slots", size_t(slots) * 16);
  grid.scan = &space("voxel.grid_scan", GridScanWords(size_t(slots) + 1, block) * 4);
  grid.point_slots = &space("voxel.point_slots", n * 8);
  grid.order = &space("voxel.order", n * 4);
  grid.sorted = &space("voxel.sorted", n * 16);
  grid.stats = &space("voxel.stats", 16);
  DeviceBuffer& numbers = space("voxel.numbers", GridScanWords(n + 1, block) * 4);
  const bool normals = c.has_normals(), colours = c.has_colours(),
             intensities = c.has_intensities();
  DeviceBuffer& normals_in = space("voxel.normals", normals ? n * 16 : 16);
  DeviceBuffer& colours_in = space("voxel.colours", colours ? n * 16 : 16);
  DeviceBuffer& intensities_in = space("voxel.intensities", intensities ? n * 4 : 16);
  DeviceBuffer& points_out = space("voxel.out_points", n * 16);
  DeviceBuffer& normals_out = space("voxel.out_normals", normals ? n * 16 : 16);
  DeviceBuffer& colours_out = space("voxel.out_colours", colours ? n * 16 : 16);
  DeviceBuffer& intensities_out = space("voxel.out_intensities", intensities ? n * 4 : 16);

  engine::CommandStream stream(device);
  {
    const std::vector<Eigen::Vector4f> staging = Packed(c.points, 1.f);
    stream.Upload(*grid.points, staging.data(), n * 16);
  }
  if (normals) {
    const std::vector<Eigen::Vector4f> staging = Packed(c.normals, 0.f);
    stream.Upload(normals_in, staging.data(), n * 16);
  }
  if (colours) {
    const std::vector<Eigen::Vector4f> staging = Packed(c.colours, 0.f);
    stream.Upload(colours_in, staging.data(), n * 16);
  }
  if (intensities) stream.Upload(intensities_in, c.intensities.data(), n * 4);
  RecordGridBuildVulkan(device, stream, grid, uint32_t(n), slots, in.voxel_size_m, nullptr);
  const shader::VoxelPush push = MakeVoxelPush(in, slots);
  const engine::ComputeKernel& flags = device.Kernel(engine::ShaderId::kVoxelFlags, 3, sizeof(push), wg);
  const engine::ComputeKernel& reduce = device.Kernel(engine::ShaderId::kVoxelReduce, 13, sizeof(push), wg);
  const FoldedGroups over_flags = FoldedGroupsFor(n + 1, wg.x);
  stream.Dispatch(flags,
                  {{grid.slots, Access::kRead},
                   {grid.point_slots, Access::kRead},
                   {&numbers, Access::kWrite}},
                  push, over_flags.x, over_flags.y);
  RecordExclusiveScan(device, stream, numbers, n + 1);
  const FoldedGroups over_points = FoldedGroupsFor(n, wg.x);
  stream.Dispatch(reduce,
                  {{grid.slots, Access::kRead},
                   {grid.scan, Access::kRead},
                   {grid.order, Access::kRead},
                   {grid.sorted, Access::kRead},
                   {grid.point_slots, Access::kRead},
                   {&numbers, Access::kRead},
                   {&normals_in, Access::kRead},
                   {&colours_in, Access::kRead},
                   {&intensities_in, Access::kRead},
                   {&points_out, Access::kWrite},
                   {&normals_out, Access::kWrite},
                   {&colours_out, Access::kWrite},
                   {&intensities_out, Access::kWrite}},
                  push, over_points.x, over_points.y);
  // The downloads run in this order after the fence: the count first, then the arrays.
  size_t count = 0;
  stream.Download(numbers, (n + 1) * 4, [&count, n](const void* data) {
    count = static_cast<const uint32_t*>(data)[n];
  });
  auto vec3s = [&count](std::vector<Eigen::Vector3f>* dst) {
    return [&count, dst](const void* data) {
      const float* f = static_cast<const float*>(data);
      dst->resize(count);
      for (size_t i = 0; i < count; ++i) {
        (*dst)[i] = Eigen::Vector3f(f[4 * i], f[4 * i + 1], f[4 * i + 2]);
      }
    };
  };
  stream.Download(points_out, n * 16, vec3s(&out->points));
  if (normals) stream.Download(normals_out, n * 16, vec3s(&out->normals));
  if (colours) stream.Download(colours_out, n * 16, vec3s(&out->colours));
  if (intensities) {
    stream.Download(intensities_out, n * 4, [&count, out](const void* data) {
      const float* f = static_cast<const float*>(data);
      out->intensities.assign(f, f + count);
    });
  }
  stream.Submit();
}

}  // namespace internal
}  // namespace vkslam
