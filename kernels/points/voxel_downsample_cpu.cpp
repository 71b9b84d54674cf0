// CPU twin of voxel_flags.comp / voxel_reduce.comp: the grid of kernels/search/spatial_grid_cpu.cpp,
// voxels numbered by their owner (lowest index), the same fixed-point sums per voxel
// (shaders/common/spatial_grid.glsl), OpenMP over voxels.
#include <omp.h>

#include "vkslam/kernels/search/spatial_grid_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/spatial_grid.glsl"
}  // namespace
}  // namespace shader

shader::VoxelPush MakeVoxelPush(const VoxelInputs& in, uint32_t slots) {
  const PointCloud& c = *in.cloud;
  shader::VoxelPush push{};
  int attributes = 0;
  if (c.has_normals()) attributes |= shader::kVoxelNormals;
  if (c.has_colours()) attributes |= shader::kVoxelColours;
  if (c.has_intensities()) attributes |= shader::kVoxelIntensities;
  push.size = shader::ivec4(int(c.size()), int(slots), attributes, 0);
  push.cell = shader::vec4(1.0f / in.voxel_size_m, in.voxel_size_m, 0.f, 0.f);
  push.intensity =
      shader::vec4(in.intensity_low, in.intensity_range, 1.0f / in.intensity_range, 0.f);
  return push;
}

void VoxelDownsampleCpu(const VoxelInputs& in, int threads, PointCloud* out) {
  const PointCloud& c = *in.cloud;
  CpuGrid grid;
  BuildGridCpu(c.points, in.voxel_size_m, threads, &grid);
  const shader::VoxelPush p = MakeVoxelPush(in, uint32_t(grid.slots.size()));
  // Voxel v's slot; voxels in increasing owner order (a scan of the owner flags).
  std::vector<uint32_t> voxel_slots;
  voxel_slots.reserve(grid.occupied);
  for (size_t i = 0; i < c.size(); ++i) {
    const uint32_t slot = grid.point_slots[i].x;
    if (grid.slots[slot].w == int(i)) voxel_slots.push_back(slot);
  }
  const int64_t voxels = int64_t(voxel_slots.size());
  const int attributes = p.size.z;
  out->points.resize(size_t(voxels));
  if (attributes & shader::kVoxelNormals) out->normals.resize(size_t(voxels));
  if (attributes & shader::kVoxelColours) out->colours.resize(size_t(voxels));
  if (attributes & shader::kVoxelIntensities) out->intensities.resize(size_t(voxels));
  const float inv_cell = p.cell.x, cell_size = p.cell.y;
#pragma omp parallel for num_threads(threads) schedule(dynamic, 256) if (voxels > 4096)
  for (int64_t v = 0; v < voxels; ++v) {
    const uint32_t slot = voxel_slots[size_t(v)];
    const shader::ivec4 s = grid.slots[slot];
    const shader::ivec3 cell(s.x, s.y, s.z);
    const uint32_t begin = grid.starts[slot], end = grid.starts[slot + 1];
    const uint32_t count = end - begin;
    shader::uvec2 sum[10];
    for (int k = 0; k < 10; ++k) sum[k] = shader::uvec2(0u);
    for (uint32_t k = begin; k < end; ++k) {
      const Eigen::Vector4f& q = grid.sorted[k];
      const shader::uvec3 offset =
          shader::FixedOffset(shader::vec3(q.x(), q.y(), q.z()), inv_cell, cell);
      sum[0] = shader::AddWide(sum[0], offset.x);
      sum[1] = shader::AddWide(sum[1], offset.y);
      sum[2] = shader::AddWide(sum[2], offset.z);
      const uint32_t j = grid.order[k];
      if (attributes & shader::kVoxelNormals) {
        const Eigen::Vector3f& n = c.normals[j];
        sum[3] = shader::AddWide(sum[3], shader::FixedUnit((n.x() + 1.0f) * 0.5f));
        sum[4] = shader::AddWide(sum[4], shader::FixedUnit((n.y() + 1.0f) * 0.5f));
        sum[5] = shader::AddWide(sum[5], shader::FixedUnit((n.z() + 1.0f) * 0.5f));
      }
      if (attributes & shader::kVoxelColours) {
        const Eigen::Vector3f& col = c.colours[j];
        sum[6] = shader::AddWide(sum[6], shader::FixedUnit(col.x()));
        sum[7] = shader::AddWide(sum[7], shader::FixedUnit(col.y()));
        sum[8] = shader::AddWide(sum[8], shader::FixedUnit(col.z()));
      }
      if (attributes & shader::kVoxelIntensities) {
        sum[9] = shader::AddWide(
            sum[9], shader::FixedUnit((c.intensities[j] - p.intensity.x) * p.intensity.z));
      }
    }
    out->points[size_t(v)] = Eigen::Vector3f(
        shader::FixedToCoordinate(cell.x, shader::MeanWide(sum[0], count), cell_size),
        shader::FixedToCoordinate(cell.y, shader::MeanWide(sum[1], count), cell_size),
        shader::FixedToCoordinate(cell.z, shader::MeanWide(sum[2], count), cell_size));
    if (attributes & shader::kVoxelNormals) {
      const shader::vec3 n =
          shader::MeanNormal(shader::MeanWide(sum[3], count), shader::MeanWide(sum[4], count),
                             shader::MeanWide(sum[5], count));
      out->normals[size_t(v)] = Eigen::Vector3f(n.x, n.y, n.z);
    }
    if (attributes & shader::kVoxelColours) {
      out->colours[size_t(v)] =
          Eigen::Vector3f(float(shader::MeanWide(sum[6], count)) * shader::kVoxelFixedStep,
                          float(shader::MeanWide(sum[7], count)) * shader::kVoxelFixedStep,
                          float(shader::MeanWide(sum[8], count)) * shader::kVoxelFixedStep);
    }
    if (attributes & shader::kVoxelIntensities) {
      out->intensities[size_t(v)] =
          shader::FixedToValue(shader::MeanWide(sum[9], count), p.intensity.x, p.intensity.y);
    }
  }
}

}  // namespace vkslam
