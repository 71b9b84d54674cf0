// CPU twin of voxel_flags.comp / voxel_reduce.comp: the same cells, voxels numbered by their
// owner (lowest index), the same fixed-point sums per voxel (shaders/common/spatial_grid.glsl).
// The device builds a grid over all points; here one serial pass in index order hashes each
// point's cell into a table sized for the voxels (not the points), which numbers voxels by first
// occurrence as it goes and adds the point into its voxel's integer sums; OpenMP then turns the
// sums into means. Integer sums do not depend on the order of addition, so the output is the
// device's bit for bit.
#include <omp.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "vkslam/kernels/search/spatial_grid_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/spatial_grid.glsl"
}  // namespace
}  // namespace shader

namespace internal {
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

namespace {

// Open-addressing table from a cell to its voxel number (CellHash, linear probing), grown
// before it is half full.
class VoxelTable {
 public:
  explicit VoxelTable(size_t expected) {
    size_t capacity = 1024;
    while (capacity < 2 * expected) capacity *= 2;
    entries_.assign(capacity, Entry{0, 0, 0, kEmpty});
  }
  // The voxel of `cell`; a new cell gets number `size()`.
  uint32_t Find(const shader::ivec3& cell) {
    const uint32_t mask = uint32_t(entries_.size() - 1);
    for (uint32_t at = shader::CellHash(cell) & mask;; at = (at + 1u) & mask) {
      Entry& e = entries_[at];
      if (e.voxel == kEmpty) {
        e = Entry{cell.x, cell.y, cell.z, size_};
        if (++size_ * 2 > entries_.size()) Grow();
        return size_ - 1;
      }
      if (e.x == cell.x && e.y == cell.y && e.z == cell.z) return e.voxel;
    }
  }
  uint32_t size() const { return size_; }

 private:
  static constexpr uint32_t kEmpty = 0xffffffffu;
  struct Entry {
    int32_t x, y, z;
    uint32_t voxel;
  };
  void Grow() {
    std::vector<Entry> old(entries_.size() * 2, Entry{0, 0, 0, kEmpty});
    old.swap(entries_);
    const uint32_t mask = uint32_t(entries_.size() - 1);
    for (const Entry& e : old) {
      if (e.voxel == kEmpty) continue;
      uint32_t at = shader::CellHash(shader::ivec3(e.x, e.y, e.z)) & mask;
      while (entries_[at].voxel != kEmpty) at = (at + 1u) & mask;
      entries_[at] = e;
    }
  }
  std::vector<Entry> entries_;
  uint32_t size_ = 0;
};

}  // namespace

void VoxelDownsampleCpu(const VoxelInputs& in, int threads, PointCloud* out) {
  const PointCloud& c = *in.cloud;
  const shader::VoxelPush p = MakeVoxelPush(in, 0u);
  const int attributes = p.size.z;
  const float inv_cell = p.cell.x, cell_size = p.cell.y;
  // Sums per voxel, `stride` words: offsets x y z, then normals, colours, intensity if present.
  const int normals_at = 3;
  const int colours_at = normals_at + ((attributes & shader::kVoxelNormals) ? 3 : 0);
  const int intensity_at = colours_at + ((attributes & shader::kVoxelColours) ? 3 : 0);
  const size_t stride = size_t(intensity_at + ((attributes & shader::kVoxelIntensities) ? 1 : 0));
  // Sized for a few points per voxel; grown as needed.
  VoxelTable table(c.size() / 4);
  std::vector<shader::ivec3> cells;  // voxel -> cell
  std::vector<uint32_t> counts;
  std::vector<uint64_t> sums;
  // At most one voxel a point: reserving touches no memory, and spares the copies of growth.
  cells.reserve(c.size());
  counts.reserve(c.size());
  sums.reserve(c.size() * stride);
  shader::ivec3 last_cell(0);
  uint32_t last = 0xffffffffu;  // consecutive points often share a voxel (organized clouds)
  for (size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3f& q = c.points[i];
    const shader::vec3 point(q.x(), q.y(), q.z());
    const shader::ivec3 cell = shader::CellOf(point, inv_cell);
    if (last == 0xffffffffu || !shader::SameCell(cell, last_cell)) {
      last = table.Find(cell);
      last_cell = cell;
      if (last == cells.size()) {
        cells.push_back(cell);
        counts.push_back(0u);
        sums.resize(sums.size() + stride, 0u);
      }
    }
    ++counts[last];
    uint64_t* sum = &sums[size_t(last) * stride];
    const shader::uvec3 offset = shader::FixedOffset(point, inv_cell, cell);
    sum[0] += offset.x;
    sum[1] += offset.y;
    sum[2] += offset.z;
    if (attributes & shader::kVoxelNormals) {
      const Eigen::Vector3f& n = c.normals[i];
      sum[normals_at + 0] += shader::FixedUnit((n.x() + 1.0f) * 0.5f);
      sum[normals_at + 1] += shader::FixedUnit((n.y() + 1.0f) * 0.5f);
      sum[normals_at + 2] += shader::FixedUnit((n.z() + 1.0f) * 0.5f);
    }
    if (attributes & shader::kVoxelColours) {
      const Eigen::Vector3f& col = c.colours[i];
      sum[colours_at + 0] += shader::FixedUnit(col.x());
      sum[colours_at + 1] += shader::FixedUnit(col.y());
      sum[colours_at + 2] += shader::FixedUnit(col.z());
    }
    if (attributes & shader::kVoxelIntensities) {
      sum[intensity_at] += shader::FixedUnit((c.intensities[i] - p.intensity.x) * p.intensity.z);
    }
  }
  const int64_t voxels = int64_t(cells.size());
  out->points.resize(size_t(voxels));
  if (attributes & shader::kVoxelNormals) out->normals.resize(size_t(voxels));
  if (attributes & shader::kVoxelColours) out->colours.resize(size_t(voxels));
  if (attributes & shader::kVoxelIntensities) out->intensities.resize(size_t(voxels));
#pragma omp parallel for num_threads(threads) schedule(dynamic, 1024) if (voxels > 16384)
  for (int64_t v = 0; v < voxels; ++v) {
    const uint64_t* sum = &sums[size_t(v) * stride];
    const uint32_t count = counts[size_t(v)];
    // The shader's mean of a 64-bit sum held as (high, low) words.
    const auto mean = [&](int k) {
      return shader::MeanWide(shader::uvec2(uint32_t(sum[k] >> 32), uint32_t(sum[k])), count);
    };
    const shader::ivec3 cell = cells[size_t(v)];
    out->points[size_t(v)] = Eigen::Vector3f(shader::FixedToCoordinate(cell.x, mean(0), cell_size),
                                             shader::FixedToCoordinate(cell.y, mean(1), cell_size),
                                             shader::FixedToCoordinate(cell.z, mean(2), cell_size));
    if (attributes & shader::kVoxelNormals) {
      const shader::vec3 n =
          shader::MeanNormal(mean(normals_at), mean(normals_at + 1), mean(normals_at + 2));
      out->normals[size_t(v)] = Eigen::Vector3f(n.x, n.y, n.z);
    }
    if (attributes & shader::kVoxelColours) {
      out->colours[size_t(v)] =
          Eigen::Vector3f(float(mean(colours_at)) * shader::kVoxelFixedStep,
                          float(mean(colours_at + 1)) * shader::kVoxelFixedStep,
                          float(mean(colours_at + 2)) * shader::kVoxelFixedStep);
    }
    if (attributes & shader::kVoxelIntensities) {
      out->intensities[size_t(v)] =
          shader::FixedToValue(mean(intensity_at), p.intensity.x, p.intensity.y);
    }
  }
}

}  // namespace internal
}  // namespace vkslam
