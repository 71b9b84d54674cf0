// CPU twin of the grid build (grid_*.comp): the same cells, hash and table layout, built
// serially in index order (cells computed in parallel), so every slot's owner is its lowest
// index and each cell's points are in increasing index order; and the CPU searches' own layout
// of the same cells (BuildSearchLayoutCpu).
#include <omp.h>

#include <algorithm>
#include <limits>
#include <vector>

#include "vkslam/kernels/search/spatial_grid_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/spatial_grid.glsl"
}  // namespace
}  // namespace shader

namespace internal {
void BuildGridCpu(const std::vector<Eigen::Vector3f>& points, float cell_size_m, int threads,
                  CpuGrid* grid) {
  const int64_t n = int64_t(points.size());
  const uint32_t slot_count = GridSlotsFor(points.size());
  const uint32_t mask = slot_count - 1u;
  const float inv_cell = 1.0f / cell_size_m;
  std::vector<shader::ivec3> cells(points.size());
#pragma omp parallel for num_threads(threads) schedule(static) if (n > 20000)
  for (int64_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = points[size_t(i)];
    cells[size_t(i)] = shader::CellOf(shader::vec3(p.x(), p.y(), p.z()), inv_cell);
  }
  grid->slots.assign(slot_count, shader::ivec4(0, 0, 0, shader::kGridNoOwner));
  grid->starts.assign(size_t(slot_count) + 1, 0u);
  grid->point_slots.resize(points.size());
  grid->occupied = 0;
  for (int64_t i = 0; i < n; ++i) {
    const shader::ivec3 cell = cells[size_t(i)];
    uint32_t slot = shader::CellHash(cell) & mask;
    for (;;) {
      shader::ivec4& s = grid->slots[slot];
      if (s.w == shader::kGridNoOwner) {
        s = shader::ivec4(cell.x, cell.y, cell.z, int(i));
        ++grid->occupied;
        break;
      }
      if (shader::SameCell(shader::ivec3(s.x, s.y, s.z), cell)) break;
      slot = (slot + 1u) & mask;
    }
    grid->point_slots[size_t(i)] = shader::uvec2(slot, grid->starts[slot]++);
  }
  uint32_t running = 0;
  for (uint32_t& start : grid->starts) {
    const uint32_t count = start;
    start = running;
    running += count;
  }
  grid->order.assign(points.size() + kGridColumnPadding, 0u);
  grid->sorted.resize(points.size());
  for (int64_t i = 0; i < n; ++i) {
    const shader::uvec2 slot_rank = grid->point_slots[size_t(i)];
    const uint32_t position = grid->starts[slot_rank.x] + slot_rank.y;
    grid->order[position] = uint32_t(i);
    const Eigen::Vector3f& p = points[size_t(i)];
    grid->sorted[position] = Eigen::Vector4f(p.x(), p.y(), p.z(), 1.f);
  }
}

void BuildSearchLayoutCpu(CpuGrid* grid) {
  const uint32_t slot_count = uint32_t(grid->slots.size());
  uint32_t cell_slots = 64;
  while (cell_slots < 2 * grid->occupied) cell_slots *= 2;
  grid->cells.assign(cell_slots, CpuGrid::Cell{0, 0, 0, 0, 0});
  grid->cell_mask = cell_slots - 1u;
  for (uint32_t slot = 0; slot < slot_count; ++slot) {
    const shader::ivec4& c = grid->slots[slot];
    if (c.w == shader::kGridNoOwner) continue;
    uint32_t at = shader::CellHash(shader::ivec3(c.x, c.y, c.z)) & grid->cell_mask;
    while (grid->cells[at].end != 0) at = (at + 1u) & grid->cell_mask;
    grid->cells[at] = {c.x, c.y, c.z, grid->starts[slot], grid->starts[slot + 1]};
  }
  const size_t n = grid->sorted.size();
  const size_t padded = n + kGridColumnPadding;
  const float inf = std::numeric_limits<float>::infinity();
  grid->sorted_x.assign(padded, inf);
  grid->sorted_y.assign(padded, inf);
  grid->sorted_z.assign(padded, inf);
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector4f& p = grid->sorted[k];
    grid->sorted_x[k] = p.x();
    grid->sorted_y[k] = p.y();
    grid->sorted_z[k] = p.z();
  }
}

}  // namespace internal
}  // namespace vkslam
