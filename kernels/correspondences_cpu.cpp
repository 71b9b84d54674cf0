// CPU twin of correspondence_search.comp and correspondence_knn.comp: the same cells, probes
// and per-candidate math (shaders/common/spatial_grid.glsl) over the grid's contiguous arrays,
// OpenMP over queries, no allocation per query.
#include <omp.h>

#include <cmath>

#include "vkslam/kernels/spatial_grid_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/spatial_grid.glsl"
}  // namespace
}  // namespace shader
namespace {

using shader::ivec3;
using shader::vec3;

struct CellRange {
  uint32_t begin = 0, end = 0;
};

// The positions of `cell`'s points (empty range when the cell holds none).
inline CellRange FindCell(const CpuGrid& grid, uint32_t mask, ivec3 cell) {
  uint32_t slot = shader::CellHash(cell) & mask;
  for (;;) {
    const shader::ivec4& s = grid.slots[slot];
    if (s.w == shader::kGridNoOwner) return {};
    if (s.x == cell.x && s.y == cell.y && s.z == cell.z) {
      return {grid.starts[slot], grid.starts[slot + 1]};
    }
    slot = (slot + 1u) & mask;
  }
}

inline bool Finite(vec3 q) {
  return std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z);
}

// Calls visit(position, target point, distance2) for every target within radius of q in the
// cells of the radius box that can matter: the query's own cell first when own_first, then every
// other cell whose CellLowerBound2 does not exceed bound() (the shaders' order and pruning).
template <typename Bound, typename Visit>
inline void ForEachWithin(const CpuGrid& grid, uint32_t mask, float inv_cell, float cell_size,
                          float radius, float radius2, vec3 q, bool own_first, Bound&& bound,
                          Visit&& visit) {
  const Eigen::Vector4f* sorted = grid.sorted.data();
  auto visit_cell = [&](ivec3 cell) {
    const CellRange range = FindCell(grid, mask, cell);
    for (uint32_t k = range.begin; k < range.end; ++k) {
      const vec3 t(sorted[k].x(), sorted[k].y(), sorted[k].z());
      const float d2 = shader::Distance2(t, q);
      if (d2 > radius2) continue;
      visit(k, t, d2);
    }
  };
  const ivec3 own = shader::CellOf(q, inv_cell);
  if (own_first) visit_cell(own);
  const ivec3 lo = shader::CellOf(vec3(q.x - radius, q.y - radius, q.z - radius), inv_cell);
  const ivec3 hi = shader::CellOf(vec3(q.x + radius, q.y + radius, q.z + radius), inv_cell);
  for (int cz = lo.z; cz <= hi.z; ++cz) {
    for (int cy = lo.y; cy <= hi.y; ++cy) {
      for (int cx = lo.x; cx <= hi.x; ++cx) {
        const ivec3 cell(cx, cy, cz);
        if (own_first && shader::SameCell(cell, own)) continue;
        if (shader::CellLowerBound2(cell, q, cell_size) > bound()) continue;
        visit_cell(cell);
      }
    }
  }
}

}  // namespace

void FindCorrespondencesCpu(const PointGrid& grid, const Eigen::Vector4f* source_points,
                            const Eigen::Vector4f* source_normals, size_t count,
                            const Eigen::Matrix4f& T_target_source,
                            const CorrespondenceOptions& options, int threads,
                            int32_t* out_index, float* out_distance2,
                            const float* source_intensities, const int32_t* previous_index) {
  const PointGrid::Storage& s = grid.storage();
  const CpuGrid& g = s.cpu;
  shader::SearchPush push{};
  SetTransformRows(T_target_source, &push);
  const shader::vec4 r0 = push.row0, r1 = push.row1, r2 = push.row2;
  const uint32_t mask = s.slot_count - 1u;
  const float inv_cell = 1.0f / s.cell_size_m;
  const float radius = options.max_distance_m;
  const float radius2 = radius * radius;
  const int mode = int(options.mode);
  const bool target_normals = !s.normals.empty();
  const bool target_intensities = s.target.has_intensities();
  int flags = 0;
  if (target_normals) flags |= shader::kSearchTargetNormals;
  if (target_intensities) flags |= shader::kSearchTargetIntensities;
  if (source_normals != nullptr) flags |= shader::kSearchSourceNormals;
  if (source_intensities != nullptr) flags |= shader::kSearchSourceIntensities;
  const shader::vec4 limits(std::cos(options.max_normal_angle_deg * float(M_PI) / 180.f),
                            std::isinf(options.max_intensity_difference)
                                ? -1.f
                                : options.max_intensity_difference,
                            0.f, 0.f);
  const Eigen::Vector4f* target_n = s.normals.data();
  const float* target_i = s.target.intensities.data();
  const uint32_t* order = g.order.data();
#pragma omp parallel for num_threads(threads) schedule(dynamic, 256) if (count > 2048)
  for (int64_t i = 0; i < int64_t(count); ++i) {
    const Eigen::Vector4f& p = source_points[i];
    const vec3 q = shader::TransformPoint(r0, r1, r2, vec3(p.x(), p.y(), p.z()));
    vec3 n(0.f);
    if (source_normals != nullptr) {
      const Eigen::Vector4f& sn = source_normals[i];
      n = shader::RotateVector(r0, r1, r2, vec3(sn.x(), sn.y(), sn.z()));
    }
    const float source_intensity = source_intensities != nullptr ? source_intensities[i] : 0.f;
    int best = -1;
    float best_key = 0.f, best_d2 = 0.f;
    const bool usable =
        Finite(q) && shader::QueryInRange(q, inv_cell) && (mode != 1 || shader::Dot3(n, n) > 0.f);
    // Warm start (nearest mode): the previous pair, when still within the radius, bounds the
    // search from the first cell on. It is a real candidate, so the result is what a cold search
    // gives; only fewer cells are probed.
    if (usable && mode == 0 && previous_index != nullptr && previous_index[i] >= 0 &&
        size_t(previous_index[i]) < s.target.size()) {
      const Eigen::Vector3f& pt = s.target.points[size_t(previous_index[i])];
      const float d2 = shader::Distance2(vec3(pt.x(), pt.y(), pt.z()), q);
      if (d2 <= radius2) {
        best = previous_index[i];
        best_key = best_d2 = d2;
      }
    }
    if (usable) {
      auto bound = [&] { return mode != 1 && best >= 0 ? best_key : radius2; };
      ForEachWithin(g, mask, inv_cell, s.cell_size_m, radius, radius2, q, true, bound,
                    [&](uint32_t k, vec3 t, float d2) {
        const int j = int(order[k]);
        float key = d2;
        if (mode == 1) {
          key = shader::LineDistance2(t, q, n);
        } else if (mode == 2) {
          const vec3 tn = target_normals ? vec3(target_n[j].x(), target_n[j].y(), target_n[j].z())
                                         : vec3(0.f);
          const float ti = target_intensities ? target_i[j] : 0.f;
          if (!shader::Compatible(tn, ti, n, source_intensity, flags, limits)) return;
        }
        if (best < 0 || shader::Precedes(key, j, best_key, best)) {
          best = j;
          best_key = key;
          best_d2 = d2;
        }
      });
    }
    out_index[i] = best;
    out_distance2[i] = best < 0 ? 0.f : best_d2;
  }
}

void FindKNearestCpu(const PointGrid& grid, const Eigen::Vector4f* queries, size_t count, int k,
                     float radius_m, int threads, int32_t* out_index, float* out_distance2) {
  const PointGrid::Storage& s = grid.storage();
  const CpuGrid& g = s.cpu;
  const uint32_t mask = s.slot_count - 1u;
  const float inv_cell = 1.0f / s.cell_size_m;
  const float radius2 = radius_m * radius_m;
  const uint32_t* order = g.order.data();
#pragma omp parallel for num_threads(threads) schedule(dynamic, 256) if (count > 2048)
  for (int64_t i = 0; i < int64_t(count); ++i) {
    const vec3 q(queries[i].x(), queries[i].y(), queries[i].z());
    int32_t* found_index = out_index + size_t(i) * size_t(k);
    float* found_d2 = out_distance2 + size_t(i) * size_t(k);
    int found = 0;
    if (Finite(q) && shader::QueryInRange(q, inv_cell)) {
      auto bound = [&] { return found == k ? found_d2[found - 1] : radius2; };
      ForEachWithin(g, mask, inv_cell, s.cell_size_m, radius_m, radius2, q, false, bound,
                    [&](uint32_t pos, vec3, float d2) {
        const int j = int(order[pos]);
        if (found == k && !shader::Precedes(d2, j, found_d2[found - 1], found_index[found - 1])) {
          return;
        }
        int at = found < k ? found : k - 1;
        if (found < k) ++found;
        while (at > 0 && shader::Precedes(d2, j, found_d2[at - 1], found_index[at - 1])) {
          found_d2[at] = found_d2[at - 1];
          found_index[at] = found_index[at - 1];
          --at;
        }
        found_d2[at] = d2;
        found_index[at] = j;
      });
    }
    for (int m = found; m < k; ++m) {
      found_index[m] = -1;
      found_d2[m] = 0.f;
    }
  }
}

}  // namespace vkslam
