// The CPU nearest search's tree (kernels/search/point_tree_backends.h): median splits down to leaves of at most
// kPointTreeLeaf points; a search climbs from its start's leaf, or descends from the root
// nearer child first, and skips every box lying beyond the best distance so far.
#include "vkslam/kernels/core/cpu_clones_internal.h"
#include "vkslam/kernels/search/point_tree_backends.h"

#include <omp.h>
#if defined(__SSE__)
#include <xmmintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "vkslam/shaders/common/glsl_cpp.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/spatial_grid.glsl"
}  // namespace
}  // namespace shader
namespace internal {
namespace {

struct Subtree {
  float lo[3], hi[3];
  uint32_t child = PointTree::kNone, first = 0, size = 0;  // as PointTree::Node's
};

// A point being placed: its coordinates next to its index, so the splits read memory in order.
struct Item {
  float p[3];
  uint32_t index;
};

// Inner nodes and leaves of the subtree over m points: fixed by m alone (median splits), which
// lets the two halves of a node be built at once into ranges known in advance.
uint32_t InnerNodes(uint32_t m, uint32_t leaf) {
  if (m <= leaf) return 0;
  return 1 + InnerNodes(m / 2, leaf) + InnerNodes(m - m / 2, leaf);
}
uint32_t Leaves(uint32_t m, uint32_t leaf) {
  if (m <= leaf) return 1;
  return Leaves(m / 2, leaf) + Leaves(m - m / 2, leaf);
}

// Subtrees over more points than this build their two halves as parallel tasks.
constexpr uint32_t kTaskPoints = 1024;

// The subtree over items[begin, end) (reordered in place into leaf order) at `place`, its inner
// nodes written from tree->nodes[at] on and its leaves from tree->leaves[leaf_at] on (both in
// pre-order).
Subtree Build(Item* items, uint32_t begin, uint32_t end, uint32_t at, uint32_t leaf_at,
              const PointTree::Place& place, PointTree* tree) {
  Subtree s;
  for (int a = 0; a < 3; ++a) {
    s.lo[a] = std::numeric_limits<float>::infinity();
    s.hi[a] = -std::numeric_limits<float>::infinity();
  }
  for (uint32_t k = begin; k < end; ++k) {
    for (int a = 0; a < 3; ++a) {
      s.lo[a] = std::min(s.lo[a], items[k].p[a]);
      s.hi[a] = std::max(s.hi[a], items[k].p[a]);
    }
  }
  if (end - begin <= tree->leaf_points) {
    tree->leaves[leaf_at] = {begin, end - begin, place};
    for (uint32_t k = begin; k < end; ++k) tree->leaf_of[items[k].index] = leaf_at;
    s.first = begin;
    s.size = end - begin;
    return s;
  }
  tree->places[at] = place;
  int axis = 0;
  for (int a = 1; a < 3; ++a) {
    if (s.hi[a] - s.lo[a] > s.hi[axis] - s.lo[axis]) axis = a;
  }
  // Ties in the coordinate go by index, so the layout does not depend on the sort's internals.
  const uint32_t middle = begin + (end - begin) / 2;
  std::nth_element(items + begin, items + middle, items + end,
                   [axis](const Item& a, const Item& b) {
                     return a.p[axis] < b.p[axis] || (a.p[axis] == b.p[axis] && a.index < b.index);
                   });
  // The left half holds coordinates <= split, the right half >= split.
  const float split = items[middle].p[axis];
  PointTree::Place halves[2] = {place, place};
  for (int c = 0; c < 2; ++c) {
    halves[c].parent = at;
    halves[c].side = uint32_t(c);
  }
  halves[0].hi[axis] = split;
  halves[1].lo[axis] = split;
  Subtree children[2];
  const uint32_t right_at = at + 1 + InnerNodes(middle - begin, tree->leaf_points);
  const uint32_t right_leaf_at = leaf_at + Leaves(middle - begin, tree->leaf_points);
#pragma omp task shared(children, halves) if (end - begin > kTaskPoints)
  children[0] = Build(items, begin, middle, at + 1, leaf_at, halves[0], tree);
  children[1] = Build(items, middle, end, right_at, right_leaf_at, halves[1], tree);
#pragma omp taskwait
  PointTree::Node& node = tree->nodes[at];
  for (int c = 0; c < 2; ++c) {
    std::copy(children[c].lo, children[c].lo + 3, node.lo[c]);
    std::copy(children[c].hi, children[c].hi + 3, node.hi[c]);
    node.child[c] = children[c].child;
    node.first[c] = children[c].first;
    node.size[c] = children[c].size;
  }
  s.child = at;
  s.first = begin;
  s.size = end - begin;
  return s;
}

constexpr size_t kColumnPadding = 3;  // a four-point block from the last position stays inside

}  // namespace

void BuildPointTree(const std::vector<Eigen::Vector3f>& points, int threads, PointTree* tree,
                    int leaf_points) {
  const uint32_t n = uint32_t(points.size());
  tree->leaf_points = uint32_t(std::max(1, leaf_points));
  const uint32_t leaf = tree->leaf_points;
  std::vector<Item> items(n);
  for (uint32_t i = 0; i < n; ++i) items[i] = {{points[i].x(), points[i].y(), points[i].z()}, i};
  tree->nodes.assign(InnerNodes(n, leaf), PointTree::Node{});
  tree->places.assign(tree->nodes.size(), PointTree::Place{});
  tree->leaves.assign(Leaves(n, leaf), PointTree::Leaf{});
  tree->leaf_of.assign(n, 0u);
  PointTree::Place whole;  // the root's cell: all of space
  for (int a = 0; a < 3; ++a) {
    whole.lo[a] = -std::numeric_limits<float>::infinity();
    whole.hi[a] = std::numeric_limits<float>::infinity();
  }
  Subtree root;
#pragma omp parallel num_threads(threads) if (n > kTaskPoints)
#pragma omp single
  root = Build(items.data(), 0, n, 0, 0, whole, tree);
  tree->root_count = root.child == PointTree::kNone ? root.size : 0;
  const float inf = std::numeric_limits<float>::infinity();
  tree->xs.assign(n + kColumnPadding, inf);
  tree->ys.assign(n + kColumnPadding, inf);
  tree->zs.assign(n + kColumnPadding, inf);
  tree->order.assign(n + kColumnPadding, 0u);
  for (uint32_t k = 0; k < n; ++k) {
    tree->xs[k] = items[k].p[0];
    tree->ys[k] = items[k].p[1];
    tree->zs[k] = items[k].p[2];
    tree->order[k] = items[k].index;
  }
}

namespace {

// The lanes of d2 that are <= bound (lane k: bit k), and whether there is one. One compare and a
// sign-bit mask on SSE: Eigen's any() of
// the comparison was a lane-by-lane reduction here, and this test runs on every block a search
// scans (measured, one thread: bunny 70.2 -> 57.3 ms, TUM 69.5 -> 63.8 ms).
inline unsigned LanesAtMost(const Eigen::Array4f& d2, float bound) {
#if defined(__SSE__)
  return unsigned(_mm_movemask_ps(_mm_cmple_ps(_mm_loadu_ps(d2.data()), _mm_set1_ps(bound))));
#else
  unsigned lanes = 0;
  for (int k = 0; k < 4; ++k) lanes |= d2[k] <= bound ? 1u << k : 0u;
  return lanes;
#endif
}
inline bool AnyAtMost(const Eigen::Array4f& d2, float bound) { return LanesAtMost(d2, bound) != 0; }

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
  // The blocks without a candidate as near as the answer only lower others2: their minimum is
  // kept lane-wise and taken once at the end (a minimum in any order is the same value).
  Eigen::Array4f beyond = Eigen::Array4f::Constant(std::numeric_limits<float>::infinity());
  for (uint32_t k = begin; k < end; k += 4) {
    const Eigen::Array4f dx = Eigen::Map<const Eigen::Array4f>(xs + k) - qx;
    const Eigen::Array4f dy = Eigen::Map<const Eigen::Array4f>(ys + k) - qy;
    const Eigen::Array4f dz = Eigen::Map<const Eigen::Array4f>(zs + k) - qz;
    const Eigen::Array4f d2 = dx * dx + dy * dy + dz * dz;
    if (!AnyAtMost(d2, *best_d2)) {
      beyond = beyond.min(d2);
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
  *others2 = std::min(*others2, beyond.minCoeff());
}

// A child of at most tree.leaf_points points is a leaf and is scanned whole; a larger one is
// an inner node.

// The descent of the search: from inner node `node`, the nearer child first and the farther
// one kept for after it, every child whose box lies beyond bound() skipped (reported to
// pruned(b)), every leaf reached given to scan(first position, count).
template <typename Bound, typename Scan, typename Pruned>
inline void Descend(const PointTree& tree, uint32_t node, shader::vec3 q, float slack,
                    Bound&& bound, Scan&& scan, Pruned&& pruned) {
  struct Pending {
    uint32_t child, first, size;
    float bound;
  };
  Pending stack[64];  // one per level of a median-split tree over < 2^32 points
  int top = 0;
  for (;;) {
    const PointTree::Node& nd = tree.nodes[node];
    const float b0 = shader::BoxLowerBound2(shader::vec3(nd.lo[0][0], nd.lo[0][1], nd.lo[0][2]),
                                            shader::vec3(nd.hi[0][0], nd.hi[0][1], nd.hi[0][2]),
                                            q, slack);
    const float b1 = shader::BoxLowerBound2(shader::vec3(nd.lo[1][0], nd.lo[1][1], nd.lo[1][2]),
                                            shader::vec3(nd.hi[1][0], nd.hi[1][1], nd.hi[1][2]),
                                            q, slack);
    const int near = b1 < b0 ? 1 : 0;
    const int far = 1 - near;
    const float near_bound = near ? b1 : b0, far_bound = near ? b0 : b1;
    if (far_bound <= bound()) {
      stack[top++] = {nd.child[far], nd.first[far], nd.size[far], far_bound};
    } else {
      pruned(far_bound);
    }
    bool descend = false;
    if (near_bound > bound()) {
      pruned(near_bound);
    } else if (nd.size[near] <= tree.leaf_points) {
      scan(nd.first[near], nd.size[near]);
    } else {
      node = nd.child[near];
      descend = true;
    }
    while (!descend && top > 0) {
      const Pending p = stack[--top];
      if (p.bound > bound()) {
        pruned(p.bound);
      } else if (p.size <= tree.leaf_points) {
        scan(p.first, p.size);
      } else {
        node = p.child;
        descend = true;
      }
    }
    if (!descend) return;
  }
}

// A whole search: without a start (start < 0) the descent from the root; with one, the start's
// leaf, then the climb through the cells above it, searching each sibling whose box lies within
// bound(), up to the first cell that holds the ball of radius sqrt(bound()) around q.
template <typename Bound, typename Scan, typename Pruned>
inline void Search(const PointTree& tree, int start, shader::vec3 q, float slack, Bound&& bound,
                   Scan&& scan, Pruned&& pruned) {
  if (tree.nodes.empty()) {
    scan(0u, tree.root_count);
    return;
  }
  if (start < 0) {
    Descend(tree, 0, q, slack, bound, scan, pruned);
    return;
  }
  const PointTree::Leaf& leaf = tree.leaves[tree.leaf_of[size_t(start)]];
  scan(leaf.begin, leaf.count);
  const float qc[3] = {q.x, q.y, q.z};
  for (const PointTree::Place* place = &leaf.place;; place = &tree.places[place->parent]) {
    // The ball inside this cell: every point outside it is farther.
    float gap = std::numeric_limits<float>::infinity();
    for (int a = 0; a < 3; ++a) {
      gap = std::min({gap, qc[a] - place->lo[a], place->hi[a] - qc[a]});
    }
    gap -= slack;
    const float outside2 = gap > 0.f ? gap * gap : 0.f;
    // (Strictly: a point outside as far as the bound may still win a tie by index.)
    if (outside2 > bound() || place->parent == PointTree::kNone) {
      pruned(outside2);
      return;
    }
    const PointTree::Node& parent = tree.nodes[place->parent];
    const int other = 1 - int(place->side);
    const float b = shader::BoxLowerBound2(
        shader::vec3(parent.lo[other][0], parent.lo[other][1], parent.lo[other][2]),
        shader::vec3(parent.hi[other][0], parent.hi[other][1], parent.hi[other][2]), q, slack);
    if (b > bound()) {
      pruned(b);
    } else if (parent.size[other] <= tree.leaf_points) {
      scan(parent.first[other], parent.size[other]);
    } else {
      Descend(tree, parent.child[other], q, slack, bound, scan, pruned);
    }
  }
}

}  // namespace

VKSLAM_CPU_CLONES
void NearestInTree(const PointTree& tree, float qx, float qy, float qz, float radius2,
                   float slack, int* best_out, float* best_d2_out, float* others2_out) {
  const float* xs = tree.xs.data();
  const float* ys = tree.ys.data();
  const float* zs = tree.zs.data();
  const uint32_t* order = tree.order.data();
  int best = *best_out;
  float best_d2 = best >= 0 ? *best_d2_out : radius2;
  float others2 = std::numeric_limits<float>::infinity();  // every point is scanned or bounded
  const Eigen::Array4f qx4(qx, qx, qx, qx), qy4(qy, qy, qy, qy), qz4(qz, qz, qz, qz);
  const shader::vec3 q(qx, qy, qz);
  const auto bound = [&] { return best_d2; };
  const auto scan = [&](uint32_t begin, uint32_t count) {
    ScanNearestBlocks(xs, ys, zs, order, begin, begin + count, qx4, qy4, qz4, &best, &best_d2,
                      &others2);
  };
  const auto pruned = [&](float b) { others2 = std::min(others2, b); };
  Search(tree, best, q, slack, bound, scan, pruned);
  *best_out = best;
  *best_d2_out = best >= 0 ? best_d2 : 0.f;
  *others2_out = others2;
}

VKSLAM_CPU_CLONES
int KNearestInTree(const PointTree& tree, float qx, float qy, float qz, float radius2,
                   float slack, int k, int start, int32_t* found_index, float* found_d2) {
  const float* xs = tree.xs.data();
  const float* ys = tree.ys.data();
  const float* zs = tree.zs.data();
  const uint32_t* order = tree.order.data();
  const Eigen::Array4f qx4(qx, qx, qx, qx), qy4(qy, qy, qy, qy), qz4(qz, qz, qz, qz);
  // The list as 64-bit keys (squared distance bits, then index): a squared distance is never
  // negative, so its bits order as the float does, and one integer comparison is Precedes.
  // (Measured, k = 20, one thread: bunny 59.7 -> 54.5 ms, TUM frame at 1 cm 35.5 -> 32.4 ms.)
  uint64_t keys[64];
  int found = 0;
  float kth = radius2;  // the bound: the k-th distance once k are found
  const auto bound = [&] { return kth; };
  const auto scan = [&](uint32_t begin, uint32_t count) {
    const uint32_t end = begin + count;
    for (uint32_t p = begin; p < end; p += 4) {
      const Eigen::Array4f dx = Eigen::Map<const Eigen::Array4f>(xs + p) - qx4;
      const Eigen::Array4f dy = Eigen::Map<const Eigen::Array4f>(ys + p) - qy4;
      const Eigen::Array4f dz = Eigen::Map<const Eigen::Array4f>(zs + p) - qz4;
      const Eigen::Array4f d2 = dx * dx + dy * dy + dz * dz;
      // Only this run's own points: one met twice would be listed twice.
      unsigned lanes = LanesAtMost(d2, kth) & ((1u << std::min(4u, end - p)) - 1u);
      while (lanes != 0) {
        const int lane = __builtin_ctz(lanes);
        lanes &= lanes - 1u;
        uint32_t bits;
        std::memcpy(&bits, &d2[lane], 4);
        const uint64_t key = (uint64_t(bits) << 32) | order[p + uint32_t(lane)];
        if (found == k && !(key < keys[k - 1])) continue;
        int at = found < k ? found : k - 1;
        if (found < k) ++found;
        while (at > 0 && key < keys[at - 1]) {
          keys[at] = keys[at - 1];
          --at;
        }
        keys[at] = key;
        if (found == k) {
          const uint32_t kth_bits = uint32_t(keys[k - 1] >> 32);
          std::memcpy(&kth, &kth_bits, 4);
        }
      }
    }
  };
  Search(tree, start, shader::vec3(qx, qy, qz), slack, bound, scan, [](float) {});
  for (int m = 0; m < found; ++m) {
    const uint32_t bits = uint32_t(keys[m] >> 32);
    std::memcpy(&found_d2[m], &bits, 4);
    found_index[m] = int32_t(uint32_t(keys[m]));
  }
  return found;
}

}  // namespace internal
}  // namespace vkslam
