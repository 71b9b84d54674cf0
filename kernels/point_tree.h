// Internal (CPU backend): a bounding-box tree over a target cloud's points, the CPU nearest
// search of ICP. The grid's cells suit the device, but on a dense scan a cell holds ~100 points
// that a converged query scans for one answer; the tree's small leaves, each with the tight box
// of its points, let that query test a few boxes and one or two leaves instead.
//
// Layout: a binary tree split at the median of its box's longest axis (std::nth_element) down to
// leaves of at most kPointTreeLeaf points. Each inner node holds both children's boxes, so one
// node read bounds both. The points are stored again in leaf order as coordinate columns
// (padded with +inf), with the target index of each position.
//
// The search is exact: the nearest target point within a radius, ties to the lowest index
// (Precedes), from the same per-candidate squared distance as the grid searches, so its answers
// are the grid search's and the device's. Like the grid's ring search it leaves a lower bound
// of the squared distance to every other target point (the certificate of ICP's warm start).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace vkslam {

constexpr int kPointTreeLeaf = 96;

struct PointTree {
  struct Node {
    float lo[2][3], hi[2][3];  // the boxes of the two children's points
    uint32_t child[2];         // an inner node's index, or a leaf's first position
    uint32_t count[2];         // a leaf's point count; 0 for an inner node
  };
  std::vector<Node> nodes;  // nodes[0] is the root (absent when the tree holds one leaf)
  uint32_t root_count = 0;  // the points of a tree that is a single leaf (then nodes is empty)
  std::vector<float> xs, ys, zs;  // coordinates at each leaf-order position, +inf padded
  std::vector<uint32_t> order;    // the target index at each position (0 in the padding)
};

// Builds the tree over `points` (at least one) on up to `threads` threads (the same tree with
// any number).
void BuildPointTree(const std::vector<Eigen::Vector3f>& points, int threads, PointTree* tree);

// The nearest target point to q within sqrt(radius2), as NearestInRings: best / best_d2 come in
// as a start (best < 0: none; a start must be a real target point with its squared distance)
// and leave as the answer (best_d2 0 with none); *others2_out gets a lower bound of the squared
// distance from q to every target point but the answer (to every point when there is none).
// Box bounds are lowered by `slack` (BoxLowerBound2) against rounding.
void NearestInTree(const PointTree& tree, float qx, float qy, float qz, float radius2,
                   float slack, int* best_out, float* best_d2_out, float* others2_out);

}  // namespace vkslam
