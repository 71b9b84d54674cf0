// PointGrid: cells counted on analytic layouts (negative coordinates, cell borders,
// duplicates), CPU vs Vulkan agreement on the grid's statistics, and bad input. Search results
// on the grid are tested in correspondences_test.cpp, voxel sums in voxel_downsample_test.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <tuple>

#include "vkslam/tests/support/test_support.h"
#include "vkslam/kernels/search/spatial_grid.h"

namespace vkslam::testing {
namespace {

class PointGridTest : public BackendTest {};

// Distinct floor(p / cell) triples, in double (exact for these binary-friendly values).
size_t DistinctCells(const std::vector<Eigen::Vector3f>& points, float cell) {
  std::set<std::tuple<long, long, long>> cells;
  for (const Eigen::Vector3f& p : points) {
    cells.insert({long(std::floor(double(p.x()) / cell)), long(std::floor(double(p.y()) / cell)),
                  long(std::floor(double(p.z()) / cell))});
  }
  return cells.size();
}

TEST_P(PointGridTest, CountsTheOccupiedCellsOfAKnownLayout) {
  // Cell 0.25 (exact in binary): points at borders belong to the cell above; negative
  // coordinates to the cell below zero; duplicates to one cell.
  const std::vector<Eigen::Vector3f> points = {
      {0.f, 0.f, 0.f},      {0.24f, 0.1f, 0.2f},  {0.25f, 0.f, 0.f},   {-0.01f, 0.f, 0.f},
      {-0.25f, 0.f, 0.f},   {-0.26f, 0.f, 0.f},   {1.f, 1.f, 1.f},     {1.f, 1.f, 1.f},
      {1.f, 1.f, 1.f},      {0.5f, -0.5f, 0.75f}, {100.f, -7.f, 3.f}};
  // (0,0,0) x2, (1,0,0), (-1,0,0) x2, (-2,0,0), (4,4,4) x3, (2,-2,3), (400,-28,12).
  const PointGrid grid(context(), MakePointCloud(points), PointGridOptions{0.25f});
  EXPECT_EQ(grid.size(), points.size());
  EXPECT_EQ(grid.occupied_cells(), 7u);
  EXPECT_EQ(grid.occupied_cells(), DistinctCells(points, 0.25f));
  EXPECT_EQ(grid.backend(), context().backend());
  EXPECT_FLOAT_EQ(grid.cell_size_m(), 0.25f);
  EXPECT_EQ(grid.target().points, points);
}

TEST_P(PointGridTest, RandomCloudsHaveAsManyCellsAsDistinctFloors) {
  std::mt19937 rng(7);
  for (int n : {1, 63, 64, 65, 3000}) {
    std::uniform_real_distribution<float> u(-1.f, 1.f);
    std::vector<Eigen::Vector3f> points(static_cast<size_t>(n));
    for (auto& p : points) p = {u(rng), u(rng), u(rng)};
    for (float cell : {0.0625f, 0.5f, 4.f}) {
      const PointGrid grid(context(), MakePointCloud(points), PointGridOptions{cell});
      EXPECT_EQ(grid.occupied_cells(), DistinctCells(points, cell)) << n << " points, " << cell;
    }
  }
}

TEST_P(PointGridTest, OnePointAndAllPointsInOneCell) {
  const PointGrid one(context(), MakePointCloud({{1.f, 2.f, 3.f}}), PointGridOptions{0.1f});
  EXPECT_EQ(one.occupied_cells(), 1u);
  const std::vector<Eigen::Vector3f> same(2000, Eigen::Vector3f(0.01f, 0.02f, 0.03f));
  const PointGrid dense(context(), MakePointCloud(same), PointGridOptions{0.1f});
  EXPECT_EQ(dense.occupied_cells(), 1u);
}

TEST_P(PointGridTest, RefusesBadInput) {
  Context& c = context();
  ExpectError([&] { PointGrid g(c, PointCloud{}, PointGridOptions{0.1f}); },
              Error::Category::kInvalidArgument, "target cloud: is empty");
  PointCloud nan = MakePointCloud({{0.f, 0.f, 0.f}, {NAN, 0.f, 0.f}});
  ExpectError([&] { PointGrid g(c, nan, PointGridOptions{0.1f}); },
              Error::Category::kInvalidArgument, "point 1 is not finite");
  const PointCloud ok = MakePointCloud({{0.f, 0.f, 0.f}});
  for (float bad : {0.f, -1.f, NAN, INFINITY}) {
    ExpectError([&] { PointGrid g(c, ok, PointGridOptions{bad}); },
                Error::Category::kInvalidArgument, "cell_size_m");
  }
  // 1e5 m / 1 mm = 1e8 cells > 2^24: refused, naming the point.
  const PointCloud far = MakePointCloud({{0.f, 0.f, 0.f}, {0.f, 1e5f, 0.f}});
  ExpectError([&] { PointGrid g(c, far, PointGridOptions{0.001f}); },
              Error::Category::kInvalidArgument, "point 1 = (0, 100000, 0)");
  // Beyond CheckPointCloud's coordinate bound.
  const PointCloud huge = MakePointCloud({{2e6f, 0.f, 0.f}});
  ExpectError([&] { PointGrid g(c, huge, PointGridOptions{1.f}); },
              Error::Category::kInvalidArgument, "point 0");
  // Same coordinates at a coarse cell are fine.
  const PointGrid coarse(c, far, PointGridOptions{10.f});
  EXPECT_EQ(coarse.occupied_cells(), 2u);
}

TEST_P(PointGridTest, KeepsTheCallersCloudUnchanged) {
  PointCloud cloud = MakePointCloud({{0.1f, 0.2f, 0.3f}, {0.4f, 0.5f, 0.6f}});
  cloud.normals = {{0.f, 0.f, 1.f}, {1.f, 0.f, 0.f}};
  cloud.intensities = {1.f, 2.f};
  const PointCloud copy = cloud;
  const PointGrid grid(context(), cloud, PointGridOptions{0.05f});
  EXPECT_EQ(cloud.points, copy.points);
  EXPECT_EQ(cloud.normals, copy.normals);
  EXPECT_EQ(grid.target().intensities, copy.intensities);
}

VKSLAM_INSTANTIATE_BACKENDS(PointGridTest);

}  // namespace
}  // namespace vkslam::testing
