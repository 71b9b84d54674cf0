// The CPU nearest search's tree (kernels/point_tree.h): median splits down to small leaves, and
// a best-first-by-child descent that skips every box lying beyond the best distance so far.
#include "vkslam/kernels/point_tree.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "vkslam/shaders/common/glsl_cpp.h"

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

struct Subtree {
  float lo[3], hi[3];
  uint32_t child = 0, count = 0;  // as PointTree::Node's
};

// A point being placed: its coordinates next to its index, so the splits read memory in order.
struct Item {
  float p[3];
  uint32_t index;
};

// Inner nodes of the subtree over m points: fixed by m alone (median splits), which lets the two
// halves of a node be built at once into node ranges known in advance.
uint32_t InnerNodes(uint32_t m) {
  if (m <= uint32_t(kPointTreeLeaf)) return 0;
  return 1 + InnerNodes(m / 2) + InnerNodes(m - m / 2);
}

// Subtrees over more points than this build their two halves as parallel tasks.
constexpr uint32_t kTaskPoints = 1024;

// The subtree over items[begin, end) (reordered in place into leaf order), its inner nodes
// written from nodes[at] on (pre-order).
Subtree Build(Item* items, uint32_t begin, uint32_t end, uint32_t at, PointTree::Node* nodes) {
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
  if (end - begin <= uint32_t(kPointTreeLeaf)) {
    s.child = begin;
    s.count = end - begin;
    return s;
  }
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
  Subtree children[2];
  const uint32_t right_at = at + 1 + InnerNodes(middle - begin);
#pragma omp task shared(children) if (end - begin > kTaskPoints)
  children[0] = Build(items, begin, middle, at + 1, nodes);
  children[1] = Build(items, middle, end, right_at, nodes);
#pragma omp taskwait
  PointTree::Node& node = nodes[at];
  for (int c = 0; c < 2; ++c) {
    std::copy(children[c].lo, children[c].lo + 3, node.lo[c]);
    std::copy(children[c].hi, children[c].hi + 3, node.hi[c]);
    node.child[c] = children[c].child;
    node.count[c] = children[c].count;
  }
  s.child = at;
  s.count = 0;
  return s;
}

constexpr size_t kColumnPadding = 3;  // a four-point block from the last position stays inside

}  // namespace

void BuildPointTree(const std::vector<Eigen::Vector3f>& points, int threads, PointTree* tree) {
  const uint32_t n = uint32_t(points.size());
  std::vector<Item> items(n);
  for (uint32_t i = 0; i < n; ++i) items[i] = {{points[i].x(), points[i].y(), points[i].z()}, i};
  tree->nodes.assign(InnerNodes(n), PointTree::Node{});
  Subtree root;
#pragma omp parallel num_threads(threads) if (n > kTaskPoints)
#pragma omp single
  root = Build(items.data(), 0, n, 0, tree->nodes.data());
  tree->root_count = root.count;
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

// The descent of the search: from the root, the nearer child first and the farther one
// kept for after it, every child whose box lies beyond bound() skipped (reported to pruned(b)),
// every leaf reached given to scan(first position, count).
template <typename Bound, typename Scan, typename Pruned>
inline void Descend(const PointTree& tree, shader::vec3 q, float slack, Bound&& bound,
                    Scan&& scan, Pruned&& pruned) {
  if (tree.nodes.empty()) {
    scan(0u, tree.root_count);
    return;
  }
  struct Pending {
    uint32_t child, count;
    float bound;
  };
  Pending stack[64];  // one per level of a median-split tree over < 2^32 points
  int top = 0;
  uint32_t node = 0;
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
      stack[top++] = {nd.child[far], nd.count[far], far_bound};
    } else {
      pruned(far_bound);
    }
    bool descend = false;
    if (near_bound > bound()) {
      pruned(near_bound);
    } else if (nd.count[near] > 0) {
      scan(nd.child[near], nd.count[near]);
    } else {
      node = nd.child[near];
      descend = true;
    }
    while (!descend && top > 0) {
      const Pending p = stack[--top];
      if (p.bound > bound()) {
        pruned(p.bound);
      } else if (p.count > 0) {
        scan(p.child, p.count);
      } else {
        node = p.child;
        descend = true;
      }
    }
    if (!descend) return;
  }
}

}  // namespace

__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"), flatten))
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
  Descend(
      tree, shader::vec3(qx, qy, qz), slack, [&] { return best_d2; },
      [&](uint32_t begin, uint32_t count) {
        ScanNearestBlocks(xs, ys, zs, order, begin, begin + count, qx4, qy4, qz4, &best,
                          &best_d2, &others2);
      },
      [&](float bound) { others2 = std::min(others2, bound); });
  *best_out = best;
  *best_d2_out = best >= 0 ? best_d2 : 0.f;
  *others2_out = others2;
}

}  // namespace vkslam
