// Internal: a bounding-box tree over a target cloud's points, the nearest search of ICP on the
// CPU backend and on a CPU Vulkan device (lavapipe: correspondence_nearest_tree.comp walks the
// same tree, built here on the host with smaller leaves; a GPU walks the device-built grid's
// cells, correspondence_nearest.comp). On the CPU a tree does better than the grid: without a
// start (the first ICP iterations, queries off the target) its boxes rule out large empty or
// distant parts of the radius in a few tests where the grid probes every cell in reach, and
// with one (a converged query) the search scans the start's leaf and mostly stops there, where
// the grid scans the query's whole cell and probes its neighbours. Measured on one thread, p2l
// (the grid's ring search -> this tree): bunny pair 92 -> 66 ms (its first search 26.2 -> 12.4
// ms), TUM pair 83 -> 71 ms, Velodyne pair 5.7 -> 5.2 ms. Leaves of 16 / 32 / 96 points: 79 /
// 77 / 72 ms on TUM; later, with the SSE block test, 64 / 96 / 128 points: 67.8 / 63.6 / 64.7
// ms.
//
// Layout: a binary tree split at the median of its box's longest axis (std::nth_element) down to
// leaves of at most kPointTreeLeaf points. Each inner node holds both children's boxes, so one
// node read bounds both. The points are stored again in leaf order as coordinate columns
// (padded with +inf), with the target index of each position.
//
// The search is exact: the nearest target point within a radius, ties to the lowest index
// (Precedes), from the same per-candidate squared distance as the grid searches, so its answers
// are the grid search's and the device's. Like the device's search it leaves a lower bound of
// the squared distance to every other target point (the certificate of ICP's warm start).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace vkslam {
namespace internal {

constexpr int kPointTreeLeaf = 96;

struct PointTree {
  static constexpr uint32_t kNone = 0xffffffffu;
  // A subtree's points are contiguous positions, so a search may scan a small subtree whole
  // rather than descend it.
  struct Node {
    float lo[2][3], hi[2][3];   // the boxes of the two children's points
    uint32_t child[2];          // an inner node's index, or kNone for a leaf
    uint32_t first[2], size[2];  // each child's positions
  };
  // Where a leaf or inner node sits: its parent node (kNone for the root), which child of it it
  // is, and its cell, the region the splits above it leave it (closed: a point on a split plane
  // may lie on either side; +-inf where no split bounds it). Every point of the subtree lies in
  // the cell, so every other point is at least as far from a query inside the cell as the
  // cell's nearest face.
  struct Place {
    uint32_t parent = kNone, side = 0;
    float lo[3], hi[3];
  };
  struct Leaf {
    uint32_t begin = 0, count = 0;  // its positions
    Place place;
  };
  std::vector<Node> nodes;    // nodes[0] is the root (absent when the tree holds one leaf)
  std::vector<Place> places;  // of each inner node
  std::vector<Leaf> leaves;   // in position order
  std::vector<uint32_t> leaf_of;  // the leaf holding each target index
  uint32_t root_count = 0;  // the points of a tree that is a single leaf (then nodes is empty)
  uint32_t leaf_points = kPointTreeLeaf;  // a subtree over at most this many points is a leaf
  std::vector<float> xs, ys, zs;  // coordinates at each leaf-order position, +inf padded
  std::vector<uint32_t> order;    // the target index at each position (0 in the padding)
};

// Builds the tree over `points` (at least one) on up to `threads` threads (the same tree with
// any number), with leaves of at most leaf_points points (the device's tree has smaller ones).
void BuildPointTree(const std::vector<Eigen::Vector3f>& points, int threads, PointTree* tree,
                    int leaf_points = kPointTreeLeaf);

// The nearest target point to q within sqrt(radius2): best / best_d2 come in
// as a start (best < 0: none; a start must be a real target point with its squared distance)
// and leave as the answer (best_d2 0 with none); *others2_out gets a lower bound of the squared
// distance from q to every target point but the answer (to every point when there is none).
// Box bounds are lowered by `slack` (BoxLowerBound2) against rounding.
// Without a start the search descends from the root. With one it scans the start's leaf first
// and climbs: at each level the sibling subtree is searched when its box lies within the best
// distance, and the climb stops at the first cell that holds the ball of the best distance
// around q (on a converged ICP query, usually the leaf's own cell).
void NearestInTree(const PointTree& tree, float qx, float qy, float qz, float radius2,
                   float slack, int* best_out, float* best_d2_out, float* others2_out);

// The k nearest target points to q within sqrt(radius2), as the grid's k-NN search lists them
// (nearest first, ties to the lowest index), into found_index / found_d2[0 .. returned count).
// start: a target index to climb from (a point near q, such as the previous query's nearest),
// or -1 to descend from the root; the answer does not depend on it.
int KNearestInTree(const PointTree& tree, float qx, float qy, float qz, float radius2,
                   float slack, int k, int start, int32_t* found_index, float* found_d2);

}  // namespace internal
}  // namespace vkslam
