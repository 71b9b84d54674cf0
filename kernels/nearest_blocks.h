// Internal to the CPU nearest searches (kernels/correspondences_cpu.cpp, point_tree_cpu.cpp):
// the test of a run of candidates four at a time. Include it after the file's copy of
// shaders/common/spatial_grid.glsl, whose Precedes it uses.
#pragma once

#include <algorithm>
#include <cstdint>

#include <Eigen/Core>

namespace vkslam {
namespace {

// Tests the candidates at positions begin..end of the coordinate columns xs / ys / zs (target
// index order[k] at position k) against q, four at a time (Distance2's operations in its order,
// so the same values). A block may run past `end` into the next positions: those are target
// points too (or the columns' +inf padding), and a search over more of the target's points
// than it needs still finds the same nearest one. best / best_d2 is the answer so far (best <
// 0: none, then best_d2 is the radius squared); others2 takes the minimum with every squared
// distance that is not the answer's (the start's point met again is skipped).
inline void ScanNearestBlocks(const float* xs, const float* ys, const float* zs,
                              const uint32_t* order, uint32_t begin, uint32_t end,
                              const Eigen::Array4f& qx, const Eigen::Array4f& qy,
                              const Eigen::Array4f& qz, int* best, float* best_d2,
                              float* others2) {
  for (uint32_t k = begin; k < end; k += 4) {
    const Eigen::Array4f dx = Eigen::Map<const Eigen::Array4f>(xs + k) - qx;
    const Eigen::Array4f dy = Eigen::Map<const Eigen::Array4f>(ys + k) - qy;
    const Eigen::Array4f dz = Eigen::Map<const Eigen::Array4f>(zs + k) - qz;
    const Eigen::Array4f d2 = dx * dx + dy * dy + dz * dz;
    const float nearest = d2.minCoeff();
    if (nearest > *best_d2) {
      *others2 = std::min(*others2, nearest);
      continue;
    }
    for (int lane = 0; lane < 4; ++lane) {
      const int j = int(order[k + uint32_t(lane)]);
      if (j == *best) continue;  // the start's point met again
      if (d2[lane] <= *best_d2 &&
          (*best < 0 || shader::Precedes(d2[lane], j, *best_d2, *best))) {
        if (*best >= 0) *others2 = std::min(*others2, *best_d2);
        *best = j;
        *best_d2 = d2[lane];
      } else {
        *others2 = std::min(*others2, d2[lane]);
      }
    }
  }
}

}  // namespace
}  // namespace vkslam
