// Point sampling (uniform, random, normal-space, curvature, LOAM): statistics against their
// binomial expectations, the documented hash reproduced here independently, normal-space
// sampling giving the walls of a room their equal share, exact CPU vs Vulkan parity,
// determinism across runs, and bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include "vkslam/tests/support/test_support.h"
#include "vkslam/kernels/points/point_sampling.h"

namespace vkslam::testing {
namespace {

using Indices = std::vector<int32_t>;
const auto kInvalid = Error::Category::kInvalidArgument;

bool StrictlyIncreasing(const Indices& v) {
  return std::adjacent_find(v.begin(), v.end(), [](int32_t a, int32_t b) { return a >= b; }) ==
         v.end();
}

// The hash point_sampling.h documents, written out again here from the paper (Jarzynski &
// Olano 2020), so a change to the shared GLSL cannot pass unnoticed.
uint32_t Pcg(uint32_t v) {
  const uint32_t state = v * 747796405u + 2891336453u;
  const uint32_t word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}

// A room seen by a scanner: 95 % floor (normal +z), 5 % walls, 1.25 % on each of +-x, +-y,
// normals perturbed by up to ~3 degrees.
std::vector<Eigen::Vector3f> FloorAndWallNormals(int n, uint32_t seed, std::vector<int>* wall) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.f, 0.02f);
  const Eigen::Vector3f axes[5] = {Eigen::Vector3f::UnitZ(), Eigen::Vector3f::UnitX(),
                                   -Eigen::Vector3f::UnitX(), Eigen::Vector3f::UnitY(),
                                   -Eigen::Vector3f::UnitY()};
  std::vector<Eigen::Vector3f> normals;
  wall->clear();
  for (int i = 0; i < n; ++i) {
    // Every 20th point is a wall point, the walls in turn.
    const int w = i % 20 == 0 ? 1 + (i / 20) % 4 : 0;
    wall->push_back(w);
    normals.push_back((axes[w] + Eigen::Vector3f(g(rng), g(rng), g(rng))).normalized());
  }
  return normals;
}

class PointSamplingTest : public BackendTest {};

TEST(PointSamplingUniform, EveryStrideThPoint) {
  EXPECT_EQ(SampleUniform(10, 3), (Indices{0, 3, 6, 9}));
  EXPECT_EQ(SampleUniform(9, 3), (Indices{0, 3, 6}));
  EXPECT_EQ(SampleUniform(3, 1), (Indices{0, 1, 2}));
  EXPECT_TRUE(SampleUniform(0, 4).empty());
  ExpectError([] { SampleUniform(10, 0); }, kInvalid, "stride = 0 must be >= 1");
}

// 20000 points at fraction 0.3: the count within 4 binomial sigmas (sigma = 65), exactly the
// points whose documented hash is under the limit, the same again on a second run, another
// subset for another seed; fraction 1 keeps everything.
TEST_P(PointSamplingTest, RandomKeepsFractionAndMatchesTheHash) {
  const size_t n = 20000;
  const float fraction = 0.3f;
  const Indices a = SampleRandom(context(), n, fraction, 1234u);
  const double sigma = std::sqrt(n * fraction * (1.0 - fraction));
  std::cout << "[ random ] kept " << a.size() << " of " << n << " (expected " << n * fraction
            << " +- " << sigma << ")\n";
  EXPECT_NEAR(double(a.size()), n * fraction, 4 * sigma);
  EXPECT_TRUE(StrictlyIncreasing(a));
  const uint32_t limit = uint32_t(std::ceil(double(fraction) * 4294967296.0) - 1.0);
  Indices expected;
  for (uint32_t i = 0; i < n; ++i) {
    if (Pcg(i ^ Pcg(1234u)) <= limit) expected.push_back(int32_t(i));
  }
  EXPECT_EQ(a, expected);
  EXPECT_EQ(SampleRandom(context(), n, fraction, 1234u), a) << "not deterministic";
  const Indices other = SampleRandom(context(), n, fraction, 1235u);
  EXPECT_NE(other, a);
  EXPECT_NEAR(double(other.size()), n * fraction, 4 * sigma);
  const Indices all = SampleRandom(context(), 1000, 1.0f, 7u);
  ASSERT_EQ(all.size(), 1000u);
  EXPECT_EQ(all.back(), 999);
  // A size that is not a multiple of 32 and one point: the tail word is handled.
  for (size_t size : {size_t(1), size_t(33), size_t(65)}) {
    for (int32_t i : SampleRandom(context(), size, 0.5f, 3u)) EXPECT_LT(size_t(i), size);
  }
  EXPECT_TRUE(SampleRandom(context(), 0, 0.5f, 1u).empty());
  ExpectError([&] { SampleRandom(context(), n, 0.f, 1u); }, kInvalid, "fraction = 0");
  ExpectError([&] { SampleRandom(context(), n, 1.5f, 1u); }, kInvalid, "must be in (0, 1]");
  ExpectError([&] { SampleRandom(context(), n, std::numeric_limits<float>::quiet_NaN(), 1u); },
              kInvalid, "fraction = nan");
}

// The point of normal-space sampling: 95 % floor + 5 % walls, target 400. The five occupied
// cells each get a quota of 80; walls (100 points each) keep ~80 each (binomial sigma 4), the
// floor ~80 (sigma 9), so the walls hold ~4/5 of the selection instead of the 5 % a random
// subset gives them.
TEST_P(PointSamplingTest, NormalSpaceGivesWallsAnEqualShare) {
  std::vector<int> wall;
  const std::vector<Eigen::Vector3f> normals = FloorAndWallNormals(8000, 5, &wall);
  NormalSpaceOptions o;
  o.target_count = 400;
  o.seed = 77;
  const Indices s = SampleNormalSpace(context(), normals, o);
  EXPECT_TRUE(StrictlyIncreasing(s));
  int per_class[5] = {0, 0, 0, 0, 0};
  for (int32_t i : s) ++per_class[wall[size_t(i)]];
  std::cout << "[ normal space ] kept " << s.size() << ": floor " << per_class[0] << ", walls "
            << per_class[1] << " " << per_class[2] << " " << per_class[3] << " " << per_class[4]
            << " (quota 80 each)\n";
  EXPECT_NEAR(per_class[0], 80, 5 * 9.0);
  for (int w = 1; w < 5; ++w) EXPECT_NEAR(per_class[w], 80, 5 * 4.0) << "wall " << w;
  EXPECT_NEAR(double(s.size()), 400, 5 * 11.0);
  EXPECT_EQ(SampleNormalSpace(context(), normals, o), s) << "not deterministic";
  // A random subset of the same size leaves the walls ~5 %.
  const Indices r = SampleRandom(context(), normals.size(), 0.05f, 77u);
  int walls_random = 0;
  for (int32_t i : r) walls_random += wall[size_t(i)] != 0;
  EXPECT_LT(walls_random, int(r.size()) / 10);
  // A target above the count keeps every point with a normal.
  o.target_count = 100000;
  EXPECT_EQ(SampleNormalSpace(context(), normals, o).size(), normals.size());
}

// Points without a normal are never selected; a lone direction keeps at most its points.
TEST_P(PointSamplingTest, NormalSpaceSkipsMissingNormalsAndRejectsBadInput) {
  std::vector<Eigen::Vector3f> normals(300, Eigen::Vector3f::Zero());
  for (size_t i = 0; i < normals.size(); i += 3) normals[i] = Eigen::Vector3f(0.f, -2.f, 0.1f);
  NormalSpaceOptions o;
  o.target_count = 1000;
  const Indices all = SampleNormalSpace(context(), normals, o);
  ASSERT_EQ(all.size(), 100u);
  for (int32_t i : all) EXPECT_EQ(i % 3, 0);
  o.target_count = 0;
  EXPECT_TRUE(SampleNormalSpace(context(), normals, o).empty());
  EXPECT_TRUE(SampleNormalSpace(context(), {}, {}).empty());
  normals[17] = Eigen::Vector3f(std::numeric_limits<float>::quiet_NaN(), 0.f, 1.f);
  ExpectError([&] { SampleNormalSpace(context(), normals, {}); }, kInvalid,
              "normal 17 is not finite");
  o.cells_per_face_side = 17;
  ExpectError([&] { SampleNormalSpace(context(), {Eigen::Vector3f::UnitX()}, o); }, kInvalid,
              "cells_per_face_side = 17 must be in [1, 16]");
}

TEST_P(PointSamplingTest, CurvatureThresholdAndTopCount) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> uni(0.f, 1.f / 3.f);
  std::vector<float> curvature(5000);
  for (float& c : curvature) c = uni(rng);
  curvature[100] = curvature[101] = 0.2f;  // exactly at the threshold: kept
  const Indices s = SampleByCurvature(context(), curvature, 0.2f);
  Indices expected;
  for (size_t i = 0; i < curvature.size(); ++i) {
    if (curvature[i] >= 0.2f) expected.push_back(int32_t(i));
  }
  EXPECT_EQ(s, expected);
  EXPECT_TRUE(SampleByCurvature(context(), {}, 0.1f).empty());
  // Top 3 with a tie at the cut: the lower index wins.
  const std::vector<float> c = {0.1f, 0.3f, 0.2f, 0.3f, 0.2f, 0.0f};
  EXPECT_EQ(SampleHighestCurvature(c, 3), (Indices{1, 2, 3}));
  EXPECT_EQ(SampleHighestCurvature(c, 10), (Indices{0, 1, 2, 3, 4, 5}));
  EXPECT_TRUE(SampleHighestCurvature(c, 0).empty());
  std::vector<float> bad = c;
  bad[4] = std::numeric_limits<float>::quiet_NaN();
  ExpectError([&] { SampleByCurvature(context(), bad, 0.1f); }, kInvalid,
              "curvature 4 is not finite");
  ExpectError([&] { SampleHighestCurvature(bad, 2); }, kInvalid, "curvature 4 is not finite");
}

// A 16-ring scan of a square room (walls at |x| = 4 m, |y| = 6 m, 720 columns per ring): LOAM
// edge points lie at the room's corners, planar points on the walls away from them; missing
// returns (NaN) make their neighbours' smoothness undefined.
PointCloud RoomScan(int rings, int width) {
  PointCloud scan;
  scan.width = width;
  scan.height = rings;
  for (int r = 0; r < rings; ++r) {
    const float elevation = float((r - rings / 2) * 2) * float(M_PI) / 180.f;
    for (int u = 0; u < width; ++u) {
      const float azimuth = 2.f * float(M_PI) * (float(u) + 0.5f) / float(width);
      const Eigen::Vector3f ray(std::cos(elevation) * std::cos(azimuth),
                                std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
      const float t = std::min(4.f / std::abs(ray.x()), 6.f / std::abs(ray.y()));
      scan.points.push_back(t * ray);
    }
  }
  return scan;
}

// Azimuth distance in columns from the nearest room corner.
int ColumnsFromCorner(int u, int width) {
  int best = width;
  for (int q = 0; q < 4; ++q) {
    const double corner_azimuth = std::atan2((q < 2 ? 6.0 : -6.0), (q == 0 || q == 3 ? 4.0 : -4.0));
    const double a = std::fmod(corner_azimuth + 2 * M_PI, 2 * M_PI);
    const double column = a / (2 * M_PI) * width - 0.5;
    best = std::min(best, int(std::round(std::abs(column - u))));
  }
  return best;
}

TEST_P(PointSamplingTest, LoamEdgesAtCornersPlanarOnWalls) {
  const int rings = 16, width = 720;
  PointCloud scan = RoomScan(rings, width);
  scan.points[5 * width + 100] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  LoamOptions o;
  const LoamFeatures f = SelectLoamFeatures(context(), scan, o);
  ASSERT_EQ(f.smoothness.size(), scan.size());
  EXPECT_TRUE(StrictlyIncreasing(f.edges));
  EXPECT_TRUE(StrictlyIncreasing(f.planar));
  // Undefined: the ring ends and the NaN point's window.
  for (int r = 0; r < rings; ++r) {
    for (int u = 0; u < o.half_window; ++u) EXPECT_EQ(f.smoothness[size_t(r * width + u)], -1.f);
  }
  for (int u = 100 - o.half_window; u <= 100 + o.half_window; ++u) {
    EXPECT_EQ(f.smoothness[size_t(5 * width + u)], -1.f) << "column " << u;
  }
  int max_edge_distance = 0;
  for (int32_t i : f.edges)
    max_edge_distance = std::max(max_edge_distance, ColumnsFromCorner(i % width, width));
  int min_planar_distance = width;
  for (int32_t i : f.planar) {
    min_planar_distance = std::min(min_planar_distance, ColumnsFromCorner(i % width, width));
    EXPECT_LT(f.smoothness[size_t(i)], o.planar_threshold);
  }
  std::cout << "[ loam ] " << f.edges.size() << " edges (farthest " << max_edge_distance
            << " columns from a corner), " << f.planar.size() << " planar (nearest "
            << min_planar_distance << " columns from a corner)\n";
  // Four corners per ring, each in one segment at most once after spacing: >= 2 per ring.
  EXPECT_GE(f.edges.size(), size_t(2 * rings));
  EXPECT_LE(max_edge_distance, o.half_window);
  EXPECT_GT(min_planar_distance, o.half_window);
  EXPECT_EQ(f.planar.size(), size_t(rings * o.segments * o.max_planar_per_segment));
  EXPECT_EQ(SelectLoamFeatures(context(), scan, o).edges, f.edges) << "not deterministic";

  LoamOptions bad = o;
  bad.half_window = 0;
  ExpectError([&] { SelectLoamFeatures(context(), scan, bad); }, kInvalid, "half_window = 0");
  PointCloud broken = scan;
  broken.width = 7;
  ExpectError([&] { SelectLoamFeatures(context(), broken, o); }, kInvalid, "width x height");
  EXPECT_TRUE(SelectLoamFeatures(context(), PointCloud{}, o).edges.empty());
}

VKSLAM_INSTANTIATE_BACKENDS(PointSamplingTest);

// Exact parity: the same indices from both backends for every sampler, on sizes around the
// 32-point words and the workgroups (1, 31, 33, 64 * 33 + 5, 40000).
class PointSamplingParityTest : public ParityTest {};

TEST_F(PointSamplingParityTest, CpuAndVulkanSelectTheSamePoints) {
  std::mt19937 rng(8);
  std::normal_distribution<float> g(0.f, 1.f);
  std::uniform_real_distribution<float> uni(0.f, 0.3f);
  for (size_t n : {size_t(1), size_t(31), size_t(33), size_t(64 * 33 + 5), size_t(40000)}) {
    EXPECT_EQ(SampleRandom(cpu(), n, 0.37f, 99u), SampleRandom(gpu(), n, 0.37f, 99u)) << n;
    std::vector<Eigen::Vector3f> normals(n);
    std::vector<float> curvature(n);
    for (size_t i = 0; i < n; ++i) {
      // Some exact axis and cell-border directions, some missing normals, the rest random.
      normals[i] = i % 11 == 0  ? Eigen::Vector3f::Zero()
                   : i % 7 == 0 ? Eigen::Vector3f(1.f, 1.f, float(i % 3))
                                : Eigen::Vector3f(g(rng), g(rng), g(rng));
      curvature[i] = uni(rng);
    }
    for (int side : {1, 4, 5, 16}) {
      NormalSpaceOptions o;
      o.target_count = n / 3 + 1;
      o.cells_per_face_side = side;
      o.seed = 5u;
      EXPECT_EQ(SampleNormalSpace(cpu(), normals, o), SampleNormalSpace(gpu(), normals, o))
          << n << " points, side " << side;
    }
    EXPECT_EQ(SampleByCurvature(cpu(), curvature, 0.1f), SampleByCurvature(gpu(), curvature, 0.1f))
        << n;
  }
  PointCloud scan = RoomScan(16, 720);
  for (size_t i = 0; i < scan.size(); i += 97) scan.points[i].setConstant(NAN);
  const LoamFeatures a = SelectLoamFeatures(cpu(), scan);
  const LoamFeatures b = SelectLoamFeatures(gpu(), scan);
  int identical = 0;
  for (size_t i = 0; i < scan.size(); ++i) {
    ASSERT_EQ(a.smoothness[i] < 0.f, b.smoothness[i] < 0.f) << "defined mask at " << i;
    ASSERT_NEAR(a.smoothness[i], b.smoothness[i],
                kLoamSmoothnessParityRel * std::max(1.f, std::abs(a.smoothness[i])))
        << "point " << i;
    identical += a.smoothness[i] == b.smoothness[i];
  }
  std::cout << "[ loam parity ] " << identical << " of " << scan.size()
            << " smoothness values bit-identical\n";
  EXPECT_EQ(a.edges, b.edges);
  EXPECT_EQ(a.planar, b.planar);
}

}  // namespace
}  // namespace vkslam::testing
