// The CPU nearest and k-nearest searches' tree (kernels/search/point_tree_backends.h) against brute force: the
// same answers as the grid searches' rule (within the radius, nearest first, ties to the lowest
// index, the same float squared distance), from any start, and a bound on the other points
// that holds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "vkslam/kernels/search/point_tree_backends.h"

namespace vkslam {
namespace {

// The squared distance as the searches compute it (Distance2: x, y, z differences, in order).
float Distance2(const Eigen::Vector3f& t, const Eigen::Vector3f& q) {
  const float dx = t.x() - q.x(), dy = t.y() - q.y(), dz = t.z() - q.z();
  return dx * dx + dy * dy + dz * dz;
}

struct Expected {
  int index = -1;
  float d2 = 0.f;
  float others2 = std::numeric_limits<float>::infinity();  // the nearest but the answer
};

Expected BruteForce(const std::vector<Eigen::Vector3f>& points, const Eigen::Vector3f& q,
                    float radius2) {
  Expected e;
  for (int j = 0; j < int(points.size()); ++j) {
    const float d2 = Distance2(points[size_t(j)], q);
    if (d2 <= radius2 && (e.index < 0 || d2 < e.d2)) {
      e.index = j;
      e.d2 = d2;
    }
  }
  for (int j = 0; j < int(points.size()); ++j) {
    if (j != e.index) e.others2 = std::min(e.others2, Distance2(points[size_t(j)], q));
  }
  return e;
}

// Points on a wavy surface with exact duplicates (ties), the kind of cloud ICP searches.
std::vector<Eigen::Vector3f> Surface(size_t n, std::mt19937* rng) {
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<Eigen::Vector3f> points;
  while (points.size() < n) {
    const float x = u(*rng), y = u(*rng);
    points.emplace_back(x, y, 0.2f * std::sin(3.f * x) * std::cos(2.f * y));
    if (points.size() % 7 == 0 && points.size() < n) points.push_back(points.back());
  }
  return points;
}

void ExpectSearchesMatch(const std::vector<Eigen::Vector3f>& points, float radius,
                         std::mt19937* rng) {
  internal::PointTree tree;
  internal::BuildPointTree(points, 2, &tree);
  std::uniform_real_distribution<float> u(-1.3f, 1.3f);
  std::uniform_int_distribution<int> pick(0, int(points.size()) - 1);
  const float radius2 = radius * radius;
  for (int k = 0; k < 400; ++k) {
    // Queries on the points themselves (ties at distance 0), near them, and anywhere.
    Eigen::Vector3f q = points[size_t(pick(*rng))];
    if (k % 3 == 1) q += 0.02f * Eigen::Vector3f(u(*rng), u(*rng), u(*rng));
    if (k % 3 == 2) q = Eigen::Vector3f(u(*rng), u(*rng), u(*rng));
    const Expected e = BruteForce(points, q, radius2);
    for (int start_kind = 0; start_kind < 3; ++start_kind) {
      int best = -1;
      float best_d2 = 0.f, others2 = -1.f;
      if (start_kind == 1) {  // a start that is a real point within the radius
        const int j = pick(*rng);
        if (Distance2(points[size_t(j)], q) <= radius2) {
          best = j;
          best_d2 = Distance2(points[size_t(j)], q);
        }
      } else if (start_kind == 2 && e.index >= 0) {  // the answer itself
        best = e.index;
        best_d2 = e.d2;
      }
      internal::NearestInTree(tree, q.x(), q.y(), q.z(), radius2, 1e-6f, &best, &best_d2, &others2);
      ASSERT_EQ(best, e.index) << "query " << k << " start kind " << start_kind;
      EXPECT_EQ(best_d2, e.index >= 0 ? e.d2 : 0.f);
      // A lower bound of every other point's squared distance, and beyond the radius when no
      // point is within it (what lets ICP skip the query next time).
      EXPECT_LE(others2, e.others2) << "query " << k;
      EXPECT_GE(others2, 0.f);
      if (e.index < 0) EXPECT_GT(others2, radius2);
    }
  }
}

TEST(PointTreeTest, NearestMatchesBruteForceOnSurfaces) {
  std::mt19937 rng(7);
  const size_t leaf = size_t(internal::kPointTreeLeaf);
  for (size_t n : {size_t(1), size_t(2), size_t(5), leaf, leaf + 1, size_t(1000), size_t(20000)}) {
    SCOPED_TRACE(n);
    const std::vector<Eigen::Vector3f> points = Surface(n, &rng);
    ExpectSearchesMatch(points, 0.05f, &rng);
    ExpectSearchesMatch(points, 10.f, &rng);  // every point in reach
  }
}

TEST(PointTreeTest, KNearestMatchesBruteForceFromAnyStart) {
  std::mt19937 rng(5);
  const std::vector<Eigen::Vector3f> points = Surface(6000, &rng);
  internal::PointTree tree;
  internal::BuildPointTree(points, 2, &tree);
  std::uniform_real_distribution<float> u(-1.2f, 1.2f);
  std::uniform_int_distribution<int> pick(0, int(points.size()) - 1);
  const float radius2 = 0.08f * 0.08f;
  for (int k : {1, 7, 20}) {
    for (int query = 0; query < 150; ++query) {
      Eigen::Vector3f q = points[size_t(pick(rng))];
      if (query % 3 == 1) q += 0.03f * Eigen::Vector3f(u(rng), u(rng), u(rng));
      if (query % 3 == 2) q = Eigen::Vector3f(u(rng), u(rng), u(rng));
      // Brute force: within the radius, by distance then index.
      std::vector<std::pair<float, int>> want;
      for (int j = 0; j < int(points.size()); ++j) {
        const float d2 = Distance2(points[size_t(j)], q);
        if (d2 <= radius2) want.emplace_back(d2, j);
      }
      std::sort(want.begin(), want.end());
      if (int(want.size()) > k) want.resize(size_t(k));
      for (int start : {-1, pick(rng), want.empty() ? -1 : want.front().second}) {
        std::vector<int32_t> index(size_t(k), -2);
        std::vector<float> d2(size_t(k), -1.f);
        const int found = internal::KNearestInTree(tree, q.x(), q.y(), q.z(), radius2, 1e-6f, k,
                                                   start, index.data(), d2.data());
        ASSERT_EQ(found, int(want.size())) << "k " << k << " query " << query;
        for (int m = 0; m < found; ++m) {
          EXPECT_EQ(index[size_t(m)], want[size_t(m)].second) << "k " << k << " rank " << m;
          EXPECT_EQ(d2[size_t(m)], want[size_t(m)].first);
        }
      }
    }
  }
}

TEST(PointTreeTest, SameTreeOnAnyNumberOfThreads) {
  std::mt19937 rng(3);
  const std::vector<Eigen::Vector3f> points = Surface(50000, &rng);
  internal::PointTree one, two;
  internal::BuildPointTree(points, 1, &one);
  internal::BuildPointTree(points, 2, &two);
  EXPECT_EQ(one.order, two.order);
  ASSERT_EQ(one.nodes.size(), two.nodes.size());
  for (size_t k = 0; k < one.nodes.size(); ++k) {
    for (int c = 0; c < 2; ++c) {
      ASSERT_EQ(one.nodes[k].child[c], two.nodes[k].child[c]) << "node " << k;
      ASSERT_EQ(one.nodes[k].size[c], two.nodes[k].size[c]) << "node " << k;
    }
  }
}

TEST(PointTreeTest, NearestMatchesBruteForceInAVolumeAndOnOnePoint) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<Eigen::Vector3f> volume(5000);
  for (Eigen::Vector3f& p : volume) p = Eigen::Vector3f(u(rng), u(rng), u(rng));
  ExpectSearchesMatch(volume, 0.1f, &rng);
  // Every point the same: all ties, the answer index 0.
  const std::vector<Eigen::Vector3f> same(300, Eigen::Vector3f(0.5f, -0.25f, 2.f));
  internal::PointTree tree;
  internal::BuildPointTree(same, 1, &tree);
  int best = 17;
  float best_d2 = Distance2(same[17], Eigen::Vector3f(0.5f, -0.25f, 2.01f)), others2 = 0.f;
  internal::NearestInTree(tree, 0.5f, -0.25f, 2.01f, 1.f, 1e-6f, &best, &best_d2, &others2);
  EXPECT_EQ(best, 0);
  EXPECT_GT(others2, 0.f);
  EXPECT_LE(others2, best_d2);  // the other points are exactly as far
}

}  // namespace
}  // namespace vkslam
