// CPU twin of correspondence_search.comp, correspondence_nearest.comp and
// correspondence_knn.comp: the same answers from the same per-candidate math
// (shaders/common/spatial_grid.glsl), OpenMP over queries, no allocation per query. The
// normal-shooting, compatible-point and k-NN searches walk the grid's cells as the shaders do;
// the nearest search, ICP's, descends a tree of boxes instead
// (kernels/search/point_tree_backends.h), with the same warm start and certificate as the device's.
#include <omp.h>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <limits>

#include "vkslam/kernels/core/shader_packing_internal.h"
#include "vkslam/kernels/search/spatial_grid_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/spatial_grid.glsl"
}  // namespace
}  // namespace shader
namespace internal {
namespace {

using shader::ivec3;
using shader::vec3;

struct CellRange {
  uint32_t begin = 0, end = 0;
};

// `cell`'s entry in the CPU grid's compact cell table, or null when the cell holds no point.
inline const CpuGrid::Cell* FindCellEntry(const CpuGrid& grid, ivec3 cell) {
  const uint32_t mask = grid.cell_mask;
  uint32_t at = shader::CellHash(cell) & mask;
  for (;;) {
    const CpuGrid::Cell& c = grid.cells[at];
    if (c.end == 0) return nullptr;
    if (c.x == cell.x && c.y == cell.y && c.z == cell.z) return &c;
    at = (at + 1u) & mask;
  }
}

// The positions of `cell`'s points (empty range when the cell holds none).
// (Looked up in the CPU grid's compact cell table: the same cells as the slot table.)
inline CellRange FindCell(const CpuGrid& grid, uint32_t, ivec3 cell) {
  const CpuGrid::Cell* c = FindCellEntry(grid, cell);
  return c == nullptr ? CellRange{} : CellRange{c->begin, c->end};
}

// The lanes of d2 that are <= bound, as bits (lane k: bit k): one compare and a sign-bit mask
// on SSE.
inline unsigned LanesAtMost(const Eigen::Array4f& d2, float bound) {
#if defined(__SSE__)
  return unsigned(_mm_movemask_ps(_mm_cmple_ps(_mm_loadu_ps(d2.data()), _mm_set1_ps(bound))));
#else
  unsigned lanes = 0;
  for (int k = 0; k < 4; ++k) lanes |= d2[k] <= bound ? 1u << k : 0u;
  return lanes;
#endif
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
  const float* xs = grid.sorted_x.data();
  const float* ys = grid.sorted_y.data();
  const float* zs = grid.sorted_z.data();
  const Eigen::Array4f qx(q.x, q.x, q.x, q.x), qy(q.y, q.y, q.y, q.y), qz(q.z, q.z, q.z, q.z);
  // Four candidates at a time from the coordinate columns (Distance2's operations in its order);
  // only those within bound() (<= the radius) are visited, in position order: the visitors
  // refuse the others anyway, since bound() only shrinks as they accept candidates.
  auto visit_cell = [&](ivec3 cell) {
    const CellRange range = FindCell(grid, mask, cell);
    for (uint32_t k = range.begin; k < range.end; k += 4) {
      const Eigen::Array4f dx = Eigen::Map<const Eigen::Array4f>(xs + k) - qx;
      const Eigen::Array4f dy = Eigen::Map<const Eigen::Array4f>(ys + k) - qy;
      const Eigen::Array4f dz = Eigen::Map<const Eigen::Array4f>(zs + k) - qz;
      const Eigen::Array4f d2 = dx * dx + dy * dy + dz * dz;
      // Lanes past the cell's end belong to other cells (or the +inf padding).
      unsigned lanes = LanesAtMost(d2, std::min(bound(), radius2)) &
                       ((1u << std::min(4u, range.end - k)) - 1u);
      while (lanes != 0) {
        const int lane = __builtin_ctz(lanes);
        lanes &= lanes - 1u;
        const uint32_t at = k + uint32_t(lane);
        visit(at, vec3(xs[at], ys[at], zs[at]), d2[lane]);
      }
    }
  };
  const ivec3 own = shader::CellOf(q, inv_cell);
  if (own_first) visit_cell(own);
  const ivec3 lo = shader::CellOf(vec3(q.x - radius, q.y - radius, q.z - radius), inv_cell);
  const ivec3 hi = shader::CellOf(vec3(q.x + radius, q.y + radius, q.z + radius), inv_cell);
  // CellLowerBound2 is a sum of per-axis terms: computed once per axis cell, they let whole
  // planes and rows of the box be skipped (the terms are CellLowerBound2's; only the order of
  // the sum differs, by rounding far below the bound's slack).
  constexpr int kMaxSpan = 16;  // radius <= 4 cells: the box spans at most 10 per axis
  if (hi.x - lo.x >= kMaxSpan || hi.y - lo.y >= kMaxSpan || hi.z - lo.z >= kMaxSpan) {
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
    return;
  }
  const float slack = 0.001f * cell_size + 0.000001f * (std::abs(q.x) + std::abs(q.y) +
                                                        std::abs(q.z));
  auto axis_term = [&](int c, float x) {
    const float l = float(c) * cell_size;
    const float e = std::max(std::max(l - x, x - (l + cell_size)) - slack, 0.0f);
    return e * e;
  };
  float bx[kMaxSpan], by[kMaxSpan], bz[kMaxSpan];
  for (int c = lo.x; c <= hi.x; ++c) bx[c - lo.x] = axis_term(c, q.x);
  for (int c = lo.y; c <= hi.y; ++c) by[c - lo.y] = axis_term(c, q.y);
  for (int c = lo.z; c <= hi.z; ++c) bz[c - lo.z] = axis_term(c, q.z);
  for (int cz = lo.z; cz <= hi.z; ++cz) {
    const float tz = bz[cz - lo.z];
    if (tz > bound()) continue;
    for (int cy = lo.y; cy <= hi.y; ++cy) {
      const float tyz = tz + by[cy - lo.y];
      if (tyz > bound()) continue;
      for (int cx = lo.x; cx <= hi.x; ++cx) {
        const ivec3 cell(cx, cy, cz);
        if (own_first && shader::SameCell(cell, own)) continue;
        if (tyz + bx[cx - lo.x] > bound()) continue;
        visit_cell(cell);
      }
    }
  }
}

// shader::CertifiedLower for a query that moved from q_last to q.
inline float CertifiedLower(float others2, vec3 q, vec3 q_last, float cell_size) {
  return shader::CertifiedLower(others2, std::sqrt(shader::Distance2(q, q_last)), q, cell_size);
}

// Whether the last search's answer j is still the nearest: every other target point is at least
// CertifiedLower from q, so j is certainly nearer when |q - t_j| is below that. Returns the bound
// for the new position, or a negative value when the answer is not certain and the query has to
// be searched.
inline float CertifiedOthers(float d2, float radius2, float others2, vec3 q, vec3 q_last,
                             float cell_size) {
  if (!(d2 <= radius2)) return -1.f;
  const float lower = CertifiedLower(others2, q, q_last, cell_size);
  if (!(lower > 0.f) || !(std::sqrt(d2) < lower)) return -1.f;
  return lower * lower;
}

// Queries per OpenMP chunk of the correspondence searches.
constexpr int kQueryChunk = 256;

}  // namespace

namespace {

// FindCorrespondencesCpu's nearest mode (ICP's search): the warm start's certificate, then the
// tree (kernels/search/point_tree_backends.h) from the last pair or the previous query's answer.
void NearestCpu(const PointGrid::Storage& s, const PointTree& tree,
                const Eigen::Vector4f* source_points, size_t count, const shader::SearchPush& push,
                float radius2, int threads, int32_t* out_index, float* out_distance2,
                const NearestWarmStart* warm) {
  const float inv_cell = 1.0f / s.cell_size_m;
  const int32_t* previous_index = warm != nullptr ? warm->previous_index : nullptr;
  const float* previous_others2 = warm != nullptr ? warm->previous_others2 : nullptr;
  float* out_others2 = warm != nullptr ? warm->out_others2 : nullptr;
  shader::Se3Rows last{};
  if (previous_others2 != nullptr) last = internal::PackSe3Rows(warm->T_previous);
#pragma omp parallel for num_threads(threads) schedule(dynamic, kQueryChunk) if (count > 2048)
  for (int64_t i = 0; i < int64_t(count); ++i) {
    const Eigen::Vector4f& p = source_points[i];
    const vec3 q = shader::TransformPoint(push.T_target_source, vec3(p.x(), p.y(), p.z()));
    int best = -1;
    float best_d2 = 0.f;
    const bool usable = Finite(q) && shader::QueryInRange(q, inv_cell);
    // Warm start: the previous pair, when still within the radius, bounds the search from the
    // start. It is a real candidate, so the result is what a cold search gives; only less of
    // the tree is searched.
    float others2 = 0.f;  // no certificate for the next search unless the tree search gives one
    bool certified = false;
    if (usable && previous_index != nullptr && previous_index[i] < 0 &&
        previous_others2 != nullptr) {
      // No target point was within the radius, and every one was at least sqrt(others2) away.
      const vec3 q_last = shader::TransformPoint(last, vec3(p.x(), p.y(), p.z()));
      const float lower = CertifiedLower(previous_others2[i], q, q_last, s.cell_size_m);
      certified = lower > 0.f && lower * lower > radius2;
      if (certified) others2 = lower * lower;
    } else if (usable && previous_index != nullptr && previous_index[i] >= 0 &&
               size_t(previous_index[i]) < s.target.size()) {
      const Eigen::Vector3f& pt = s.target.points[size_t(previous_index[i])];
      const float d2 = shader::Distance2(vec3(pt.x(), pt.y(), pt.z()), q);
      if (d2 <= radius2) {
        best = previous_index[i];
        best_d2 = d2;
      }
      if (previous_others2 != nullptr) {
        const vec3 q_last = shader::TransformPoint(last, vec3(p.x(), p.y(), p.z()));
        const float bound =
            CertifiedOthers(d2, radius2, previous_others2[i], q, q_last, s.cell_size_m);
        certified = bound >= 0.f;
        if (certified) others2 = bound;
      }
    }
    if (!certified && usable) {
      // The previous query's answer, a real candidate too: source clouds come in scan or voxel
      // order, so it is usually near this one's and bounds a cold search from its start.
      // (Within a chunk, which one thread runs in order: the same start whatever the threads.)
      const int neighbour = i % kQueryChunk != 0 ? out_index[i - 1] : -1;
      if (neighbour >= 0 && neighbour != best) {
        const Eigen::Vector3f& t = s.target.points[size_t(neighbour)];
        const float d2 = shader::Distance2(vec3(t.x(), t.y(), t.z()), q);
        if (d2 <= radius2 && (best < 0 || shader::Precedes(d2, neighbour, best_d2, best))) {
          best = neighbour;
          best_d2 = d2;
        }
      }
      // The tree's bounds are the same float differences, squares and sums as Distance2 (rounding
      // is monotonic, so they never exceed a distance they bound); the slack is a margin only.
      const float slack = 0.000001f * (std::abs(q.x) + std::abs(q.y) + std::abs(q.z));
      NearestInTree(tree, q.x, q.y, q.z, radius2, slack, &best, &best_d2, &others2);
    }
    out_index[i] = best;
    out_distance2[i] = best < 0 ? 0.f : best_d2;
    if (out_others2 != nullptr) out_others2[i] = others2;
  }
}

}  // namespace

void FindCorrespondencesCpu(const PointGrid& grid, const Eigen::Vector4f* source_points,
                            const Eigen::Vector4f* source_normals, size_t count,
                            const Eigen::Matrix4f& T_target_source,
                            const CorrespondenceOptions& options, int threads,
                            int32_t* out_index, float* out_distance2,
                            const float* source_intensities, const NearestWarmStart* warm) {
  const PointGrid::Storage& s = grid.storage();
  const int mode = int(options.mode);
  shader::SearchPush push{};
  push.T_target_source = internal::PackSe3Rows(T_target_source);
  const float radius = options.max_distance_m;
  const float radius2 = radius * radius;
  if (mode == shader::kSearchNearest) {
    NearestCpu(s, NearestTreeCpu(grid), source_points, count, push, radius2, threads, out_index,
               out_distance2, warm);
    return;
  }
  // Normal shooting and compatible points walk the grid's cells as the shader does.
  const CpuGrid& cells = CellsCpu(grid);
  const shader::Se3Rows& T = push.T_target_source;
  const uint32_t mask = s.slot_count - 1u;
  const float inv_cell = 1.0f / s.cell_size_m;
  const bool target_normals = !s.normals.empty();
  const bool target_intensities = !s.intensities.empty();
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
  const float* target_i = s.intensities.data();
  const uint32_t* order = cells.order.data();
#pragma omp parallel for num_threads(threads) schedule(dynamic, kQueryChunk) if (count > 2048)
  for (int64_t i = 0; i < int64_t(count); ++i) {
    const Eigen::Vector4f& p = source_points[i];
    const vec3 q = shader::TransformPoint(T, vec3(p.x(), p.y(), p.z()));
    vec3 n(0.f);
    if (source_normals != nullptr) {
      const Eigen::Vector4f& sn = source_normals[i];
      n = shader::RotateVector(T, vec3(sn.x(), sn.y(), sn.z()));
    }
    const float source_intensity = source_intensities != nullptr ? source_intensities[i] : 0.f;
    int best = -1;
    float best_key = 0.f, best_d2 = 0.f;
    const bool usable = Finite(q) && shader::QueryInRange(q, inv_cell) &&
                        (mode != shader::kSearchNormalShooting || shader::Dot3(n, n) > 0.f);
    if (usable) {
      auto bound = [&] {
        return mode != shader::kSearchNormalShooting && best >= 0 ? best_key : radius2;
      };
      ForEachWithin(cells, mask, inv_cell, s.cell_size_m, radius, radius2, q, true, bound,
                    [&](uint32_t k, vec3 t, float d2) {
        const int j = int(order[k]);
        float key = d2;
        if (mode == shader::kSearchNormalShooting) {
          key = shader::LineDistance2(t, q, n);
        } else if (mode == shader::kSearchCompatible) {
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
  const PointTree& tree = NearestTreeCpu(grid);
  const float inv_cell = 1.0f / s.cell_size_m;
  const float radius2 = radius_m * radius_m;
#pragma omp parallel for num_threads(threads) schedule(dynamic, kQueryChunk) if (count > 2048)
  for (int64_t i = 0; i < int64_t(count); ++i) {
    const vec3 q(queries[i].x(), queries[i].y(), queries[i].z());
    int32_t* found_index = out_index + size_t(i) * size_t(k);
    float* found_d2 = out_distance2 + size_t(i) * size_t(k);
    int found = 0;
    if (Finite(q) && shader::QueryInRange(q, inv_cell)) {
      // The tree climbs from the previous query's nearest point (queries come in scan or voxel
      // order, so it is usually close; within a chunk, so the same whatever the threads).
      const int start = i % kQueryChunk != 0 ? out_index[size_t(i - 1) * size_t(k)] : -1;
      const float slack = 0.000001f * (std::abs(q.x) + std::abs(q.y) + std::abs(q.z));
      found = KNearestInTree(tree, q.x, q.y, q.z, radius2, slack, k, start, found_index,
                             found_d2);
    }
    for (int m = found; m < k; ++m) {
      found_index[m] = -1;
      found_d2[m] = 0.f;
    }
  }
}

}  // namespace internal
}  // namespace vkslam
