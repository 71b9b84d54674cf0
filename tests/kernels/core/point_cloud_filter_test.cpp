// RemoveNonFinitePoints (kernels/core/point_cloud.h): drops the missing points of an organized
// cloud with their attributes, keeps the others in order.
#include <gtest/gtest.h>

#include <cmath>

#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam::testing {
namespace {

TEST(PointCloud, RemoveNonFinitePointsKeepsOrderAndAttributes) {
  const float nan = std::nanf(""), inf = INFINITY;
  PointCloud c;
  c.points = {{0, 0, 1}, {nan, nan, nan}, {1, 2, 3}, {inf, 0, 0}, {4, 5, 6}, {0, nan, 0}};
  for (size_t i = 0; i < c.points.size(); ++i) {
    c.normals.push_back({0, 0, float(i)});
    c.intensities.push_back(float(i));
  }
  c.width = 3;
  c.height = 2;
  EXPECT_EQ(RemoveNonFinitePoints(&c), 3u);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c.points[1], Eigen::Vector3f(1, 2, 3));
  EXPECT_EQ(c.points[2], Eigen::Vector3f(4, 5, 6));
  EXPECT_EQ(c.normals.size(), 3u);
  EXPECT_EQ(c.normals[2].z(), 4.f);
  EXPECT_EQ(c.intensities, (std::vector<float>{0.f, 2.f, 4.f}));
  EXPECT_TRUE(c.colours.empty());
  EXPECT_EQ(c.width, 3);
  EXPECT_EQ(c.height, 1);  // no longer a raster

  // Nothing to drop: the cloud, organized or not, is left as it was.
  PointCloud organized = MakePointCloud({{0, 0, 1}, {0, 1, 1}});
  organized.width = 1;
  organized.height = 2;
  EXPECT_EQ(RemoveNonFinitePoints(&organized), 0u);
  EXPECT_EQ(organized.height, 2);
  PointCloud empty;
  EXPECT_EQ(RemoveNonFinitePoints(&empty), 0u);
}

}  // namespace
}  // namespace vkslam::testing
