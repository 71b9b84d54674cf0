// CPU twin of correspondence_search.comp and correspondence_knn.comp: the same cells, probes
// and per-candidate math (shaders/common/spatial_grid.glsl) over the grid's contiguous arrays,
// OpenMP over queries, no allocation per query.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "vkslam/kernels/spatial_grid_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/spatial_grid.glsl"
}  // namespace
}  // namespace shader
}  // namespace vkslam
#include "vkslam/kernels/nearest_blocks.h"
namespace vkslam {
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

// shader::BoxLowerBound2 of a cell's box lo..hi (as float[3]).
inline float BoxLowerBound2(const float* lo, const float* hi, vec3 q, float slack) {
  return shader::BoxLowerBound2(vec3(lo[0], lo[1], lo[2]), vec3(hi[0], hi[1], hi[2]), q, slack);
}

// The positions of `cell`'s points (empty range when the cell holds none).
// (Looked up in the CPU grid's compact cell table: the same cells as the slot table.)
inline CellRange FindCell(const CpuGrid& grid, uint32_t, ivec3 cell) {
  const CpuGrid::Cell* c = FindCellEntry(grid, cell);
  return c == nullptr ? CellRange{} : CellRange{c->begin, c->end};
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

// floor(x) as an int, exact for |x| < 2^30. Baseline x86-64 (SSE2) has no rounding
// instruction, and floorf's portable sequence was a fifth of the search's instructions.
inline int FloorInRange(float x) {
  const int i = int(x);
  return float(i) > x ? i - 1 : i;
}

// Queries whose |coordinate| / cell stays below this take NearestInRings: there the rounding of
// p * (1 / cell) stays well inside the 1e-3-cell slack of the bounds and the ring margin.
constexpr float kRingQueryLimit = 8192.0f;

// The rings NearestInRings walks for a radius: every cell with a point within the radius of a
// query is at most ceil(radius / cell) cells from the query's own cell (plus a rounding margin).
inline int RingsFor(float radius, float inv_cell) {
  return int(std::ceil(radius * inv_cell + 0.002f));
}

// Nearest mode's search: the query's own cell, then the rings of cells around it (Chebyshev
// distance 1, 2, ...), skipping every cell whose lower bound exceeds the best squared distance
// found so far and stopping at the first ring that lies wholly beyond it. The bound of a cell is
// the sum of per-axis terms (CellLowerBound2's, slack included), so each is computed once per
// axis offset rather than per cell. It never skips a cell that can hold a
// closer point, so the result is the generic walk's. best / best_d2 come in as the warm start
// (best < 0: none) and leave as the answer. rings <= kMaxRing; |q| * inv_cell < kRingQueryLimit.
// *others2_out gets a lower bound of the squared distance from q to every target point other
// than the answer (the second-nearest point seen, the bound of every cell skipped, the distance
// to the faces of the ring box beyond it; with no answer, of every target point), from which
// the next ICP search may certify the answer, or that there is none, without searching.
// Cloned for AVX-512, AVX2 and baseline x86-64 (the same operations in each; a few per cent
// faster than the baseline build in a perf profile).
constexpr int kMaxRing = 16;
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"), flatten))
void NearestInRings(const CpuGrid& grid, float inv_cell, float cell_size, int rings,
                    float radius2, vec3 q, int* best_out, float* best_d2_out, float* others2_out) {
  const float* xs = grid.sorted_x.data();
  const float* ys = grid.sorted_y.data();
  const float* zs = grid.sorted_z.data();
  const uint32_t* order = grid.order.data();
  int best = *best_out;
  float best_d2 = best >= 0 ? *best_d2_out : radius2;
  // CellOf(q, inv_cell), which for these queries is a plain floor.
  const ivec3 own(FloorInRange(q.x * inv_cell), FloorInRange(q.y * inv_cell),
                  FloorInRange(q.z * inv_cell));
  const float slack = 0.001f * cell_size + 0.000001f * (std::abs(q.x) + std::abs(q.y) +
                                                        std::abs(q.z));
  // axis[a][rings + d]: squared bound along axis a of the cells at offset d from the own cell,
  // from the query's gaps to its own cell's faces: (gap + (|d| - 1) cell - slack)^2 (CellLowerBound2
  // up to rounding far below the slack).
  float axis[3][2 * kMaxRing + 1];
  const int own_c[3] = {own.x, own.y, own.z};
  const float qc[3] = {q.x, q.y, q.z};
  float box_gap = INFINITY;  // from q to the outside of the ring box, less the slack
  for (int a = 0; a < 3; ++a) {
    const float low_face = float(own_c[a]) * cell_size;
    const float below = qc[a] - low_face - slack;               // to the cells at d < 0
    const float above = low_face + cell_size - qc[a] - slack;   // to the cells at d > 0
    box_gap = std::min({box_gap, below + float(rings) * cell_size,
                        above + float(rings) * cell_size});
    float* row = axis[a] + rings;
    row[0] = 0.0f;
    for (int d = 1; d <= rings; ++d) {
      const float step = float(d - 1) * cell_size;
      const float b = std::max(below + step, 0.0f);
      const float t = std::max(above + step, 0.0f);
      row[-d] = b * b;
      row[d] = t * t;
    }
  }
  const Eigen::Array4f qx(q.x, q.x, q.x, q.x), qy(q.y, q.y, q.y, q.y), qz(q.z, q.z, q.z, q.z);
  float others2 = box_gap > 0.f ? box_gap * box_gap : 0.f;  // every point beyond the rings
  auto visit = [&](ivec3 cell) {
    const CpuGrid::Cell* entry = FindCellEntry(grid, cell);
    if (entry == nullptr) return;
    const float box = BoxLowerBound2(entry->lo, entry->hi, q, slack);
    if (box > best_d2) {
      others2 = std::min(others2, box);
      return;
    }
    ScanNearestBlocks(xs, ys, zs, order, entry->begin, entry->end, qx, qy, qz, &best, &best_d2,
                      &others2);
  };
  visit(own);
  const float* ax = axis[0] + rings;
  const float* ay = axis[1] + rings;
  const float* az = axis[2] + rings;
  for (int r = 1; r <= rings; ++r) {
    const float ring_bound = std::min({ax[-r], ax[r], ay[-r], ay[r], az[-r], az[r]});
    if (ring_bound > best_d2) {  // this ring and every one beyond it
      others2 = std::min(others2, ring_bound);
      break;
    }
    for (int dz = -r; dz <= r; ++dz) {
      const float bz = az[dz];
      if (bz > best_d2) {
        others2 = std::min(others2, bz);
        continue;
      }
      const bool z_face = dz == -r || dz == r;
      for (int dy = -r; dy <= r; ++dy) {
        const float byz = bz + ay[dy];
        if (byz > best_d2) {
          others2 = std::min(others2, byz);
          continue;
        }
        const bool face = z_face || dy == -r || dy == r;
        // Off the z and y faces only the two x faces belong to ring r.
        const int step = face ? 1 : 2 * r;
        for (int dx = -r; dx <= r; dx += step) {
          const float bound = byz + ax[dx];
          if (bound > best_d2) {
            others2 = std::min(others2, bound);
            continue;
          }
          visit(ivec3(own.x + dx, own.y + dy, own.z + dz));
        }
      }
    }
  }
  *best_out = best;
  *best_d2_out = best >= 0 ? best_d2 : 0.f;
  *others2_out = others2;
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

// Nearest searches whose start (the last answer or the previous query's) lies within this many
// cells take the grid's ring search: their answer is in or next to the query's own cell, which
// the grid reaches in one probe. The others (no start, or a far one: the first ICP iterations,
// queries off the target) descend the tree, whose boxes rule out large empty or distant parts
// of the radius in a few tests where the grid probes every cell in reach. Measured on the
// bunny pair (p2l, 1 thread): first search 26.2 ms with the rings alone, 12.4 ms with the tree;
// 0.25 / 0.5 / 1 cells made no difference beyond noise on TUM or the bunny.
constexpr float kRingStartCells = 0.5f;

// Queries per OpenMP chunk of the correspondence searches.
constexpr int kQueryChunk = 256;

}  // namespace

void FindCorrespondencesCpu(const PointGrid& grid, const Eigen::Vector4f* source_points,
                            const Eigen::Vector4f* source_normals, size_t count,
                            const Eigen::Matrix4f& T_target_source,
                            const CorrespondenceOptions& options, int threads,
                            int32_t* out_index, float* out_distance2,
                            const float* source_intensities, const NearestWarmStart* warm) {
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
  const uint32_t* order = g.order.data();
  const int rings = RingsFor(radius, inv_cell);
  const PointTree* tree = mode == 0 ? &NearestTreeCpu(grid, threads) : nullptr;
  const float ring_start2 = kRingStartCells * kRingStartCells * s.cell_size_m * s.cell_size_m;
  const int32_t* previous_index = warm != nullptr ? warm->previous_index : nullptr;
  const float* previous_others2 = warm != nullptr ? warm->previous_others2 : nullptr;
  float* out_others2 = warm != nullptr ? warm->out_others2 : nullptr;
  shader::vec4 l0(0.f), l1(0.f), l2(0.f);
  if (previous_others2 != nullptr) {
    shader::SearchPush last{};
    SetTransformRows(warm->T_previous, &last);
    l0 = last.row0;
    l1 = last.row1;
    l2 = last.row2;
  }
#pragma omp parallel for num_threads(threads) schedule(dynamic, kQueryChunk) if (count > 2048)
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
    float others2 = 0.f;  // no certificate for the next search unless the ring search gives one
    bool certified = false;
    if (usable && mode == 0 && previous_index != nullptr && previous_index[i] < 0 &&
        previous_others2 != nullptr) {
      // No target point was within the radius, and every one was at least sqrt(others2) away.
      const vec3 q_last = shader::TransformPoint(l0, l1, l2, vec3(p.x(), p.y(), p.z()));
      const float lower = CertifiedLower(previous_others2[i], q, q_last, s.cell_size_m);
      certified = lower > 0.f && lower * lower > radius2;
      if (certified) others2 = lower * lower;
    } else if (usable && mode == 0 && previous_index != nullptr && previous_index[i] >= 0 &&
        size_t(previous_index[i]) < s.target.size()) {
      const Eigen::Vector3f& pt = s.target.points[size_t(previous_index[i])];
      const float d2 = shader::Distance2(vec3(pt.x(), pt.y(), pt.z()), q);
      if (d2 <= radius2) {
        best = previous_index[i];
        best_key = best_d2 = d2;
      }
      if (previous_others2 != nullptr) {
        const vec3 q_last = shader::TransformPoint(l0, l1, l2, vec3(p.x(), p.y(), p.z()));
        const float bound =
            CertifiedOthers(d2, radius2, previous_others2[i], q, q_last, s.cell_size_m);
        certified = bound >= 0.f;
        if (certified) others2 = bound;
      }
    }
    if (certified) {
      // best is the previous answer, certainly still the nearest.
    } else if (usable && tree != nullptr) {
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
      if (best >= 0 && best_d2 <= ring_start2 && rings <= kMaxRing &&
          std::max({std::abs(q.x), std::abs(q.y), std::abs(q.z)}) * inv_cell < kRingQueryLimit) {
        NearestInRings(g, inv_cell, s.cell_size_m, rings, radius2, q, &best, &best_d2,
                       &others2);
      } else {
        const float slack = 0.001f * s.cell_size_m +
                            0.000001f * (std::abs(q.x) + std::abs(q.y) + std::abs(q.z));
        NearestInTree(*tree, q.x, q.y, q.z, radius2, slack, &best, &best_d2, &others2);
      }
      best_key = best_d2;
    } else if (usable) {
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
    if (out_others2 != nullptr) out_others2[i] = others2;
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
      ForEachWithin(g, mask, inv_cell, s.cell_size_m, radius_m, radius2, q, true, bound,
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
