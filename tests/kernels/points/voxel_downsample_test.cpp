// VoxelDownsample: analytic voxels, a double-precision brute-force reference (within the
// fixed-point step), exact CPU vs Vulkan parity, and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <tuple>
#include <utility>

#include "vkslam/tests/support/test_support.h"
#include "vkslam/host/io/point_cloud_io.h"
#include "vkslam/kernels/points/voxel_downsample.h"

namespace vkslam::testing {
namespace {

class VoxelDownsampleTest : public BackendTest {};

TEST_P(VoxelDownsampleTest, CentroidsOfKnownVoxelsInFirstOccurrenceOrder) {
  PointCloud c = MakePointCloud({{0.6f, 0.1f, 0.1f}, {0.1f, 0.1f, 0.1f}, {0.9f, 0.3f, 0.1f},
                                 {0.3f, 0.3f, 0.3f}, {-0.5f, 0.25f, 0.25f}});
  c.normals = {{0, 0, 1}, {1, 0, 0}, {0, 0, 1}, {1, 0, 0}, {0, 1, 0}};
  c.colours = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 1, 0}, {0.5f, 0.5f, 0.5f}};
  c.intensities = {10.f, 20.f, 30.f, 40.f, 50.f};
  const PointCloud out = VoxelDownsample(context(), c, 0.5f);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out.width, 3);
  // Voxel (1,0,0) first (point 0), then (0,0,0) (point 1), then (-1,0,0).
  const double step = 0.5 * kVoxelCentroidTolerance;
  EXPECT_NEAR(out.points[0].x(), 0.75, step + 1e-6);
  EXPECT_NEAR(out.points[0].y(), 0.2, step + 1e-6);
  EXPECT_NEAR(out.points[1].x(), 0.2, step + 1e-6);
  EXPECT_NEAR(out.points[1].z(), 0.2, step + 1e-6);
  EXPECT_NEAR(out.points[2].x(), -0.5, step + 1e-6);
  EXPECT_NEAR((out.normals[0] - Eigen::Vector3f(0, 0, 1)).norm(), 0, 1e-5);
  EXPECT_NEAR((out.normals[1] - Eigen::Vector3f(1, 0, 0)).norm(), 0, 1e-5);
  EXPECT_NEAR((out.colours[0] - Eigen::Vector3f(0.5f, 0, 0.5f)).norm(), 0, 1e-5);
  EXPECT_NEAR(out.intensities[0], 20.f, 1e-3);
  EXPECT_NEAR(out.intensities[1], 30.f, 1e-3);
  EXPECT_NEAR(out.intensities[2], 50.f, 1e-3);
  // Opposite normals cancel to zero.
  PointCloud cancel = MakePointCloud({{0.1f, 0.1f, 0.1f}, {0.2f, 0.2f, 0.2f}});
  cancel.normals = {{0, 0, 1}, {0, 0, -1}};
  EXPECT_EQ(VoxelDownsample(context(), cancel, 1.f).normals[0], Eigen::Vector3f::Zero());
}

TEST_P(VoxelDownsampleTest, MatchesADoublePrecisionReference) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-2.f, 2.f);
  PointCloud c;
  for (int i = 0; i < 4000; ++i) c.points.push_back({u(rng), u(rng), 0.5f * u(rng)});
  for (int i = 0; i < 500; ++i) c.points.push_back(c.points[size_t(i)]);  // duplicates
  c.width = int(c.size());
  for (float voxel : {0.05f, 0.25f, 1.f}) {
    const PointCloud out = VoxelDownsample(context(), c, voxel);
    // Reference: voxels by the library's cell rule, in first-occurrence order.
    std::map<std::tuple<int, int, int>, size_t> index;
    std::vector<Eigen::Vector3d> sums;
    std::vector<int> counts;
    const float inv = 1.f / voxel;
    for (const Eigen::Vector3f& p : c.points) {
      const auto key = std::make_tuple(int(std::floor(p.x() * inv)), int(std::floor(p.y() * inv)),
                                       int(std::floor(p.z() * inv)));
      auto it = index.emplace(key, sums.size()).first;
      if (it->second == sums.size()) {
        sums.push_back(Eigen::Vector3d::Zero());
        counts.push_back(0);
      }
      sums[it->second] += p.cast<double>();
      ++counts[it->second];
    }
    ASSERT_EQ(out.size(), sums.size()) << "voxel " << voxel;
    double worst = 0;
    for (size_t v = 0; v < sums.size(); ++v) {
      const Eigen::Vector3d mean = sums[v] / counts[v];
      const double tolerance =
          kVoxelCentroidTolerance * voxel + 4 * 1.2e-7 * mean.cwiseAbs().maxCoeff();
      const double error = (out.points[v].cast<double>() - mean).cwiseAbs().maxCoeff();
      worst = std::max(worst, error / tolerance);
      ASSERT_LE(error, tolerance) << "voxel " << v << " of size " << voxel;
    }
    std::printf("[ voxel    ] %.2f m: %zu voxels, worst error %.2f of the tolerance\n", voxel,
                out.size(), worst);
  }
}

TEST_P(VoxelDownsampleTest, RefusesBadInput) {
  Context& c = context();
  ExpectError([&] { VoxelDownsample(c, PointCloud{}, 0.1f); }, Error::Category::kInvalidArgument,
              "cloud: is empty");
  ExpectError([&] { VoxelDownsample(c, MakePointCloud({{0, 0, 0}, {0, NAN, 0}}), 0.1f); },
              Error::Category::kInvalidArgument, "point 1 is not finite");
  ExpectError([&] { VoxelDownsample(c, MakePointCloud({{0, 0, 0}}), 0.f); },
              Error::Category::kInvalidArgument, "voxel_size_m = 0");
  ExpectError([&] { VoxelDownsample(c, MakePointCloud({{0, 0, 0}, {9e5f, 0, 0}}), 0.01f); },
              Error::Category::kInvalidArgument, "point 1 = (900000, 0, 0)");
  const PointCloud one = VoxelDownsample(c, MakePointCloud({{1.f, 2.f, 3.f}}), 0.1f);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_NEAR((one.points[0] - Eigen::Vector3f(1.f, 2.f, 3.f)).norm(), 0, 1e-5);
}

VKSLAM_INSTANTIATE_BACKENDS(VoxelDownsampleTest);

class VoxelDownsampleParityTest : public ParityTest {};

// Every attribute, bit for bit.
TEST_F(VoxelDownsampleParityTest, CpuAndVulkanAgreeExactly) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-1.f, 1.f), u01(0.f, 1.f);
  PointCloud c;
  for (int i = 0; i < 20000; ++i) {
    c.points.push_back({u(rng), u(rng), u(rng)});
    c.normals.push_back(Eigen::Vector3f(u(rng), u(rng), u(rng)).normalized());
    c.colours.push_back({u01(rng), u01(rng), u01(rng)});
    c.intensities.push_back(100.f * u(rng));
  }
  c.width = int(c.size());
  for (float voxel : {0.02f, 0.1f, 0.5f}) {
    const PointCloud a = VoxelDownsample(cpu(), c, voxel);
    const PointCloud b = VoxelDownsample(gpu(), c, voxel);
    ASSERT_EQ(a.size(), b.size());
    size_t differ = 0;
    for (size_t v = 0; v < a.size(); ++v) {
      differ += a.points[v] != b.points[v] || a.normals[v] != b.normals[v] ||
                a.colours[v] != b.colours[v] || a.intensities[v] != b.intensities[v];
    }
    EXPECT_EQ(differ, 0u) << "voxel " << voxel << ": " << a.size() << " voxels";
  }
}

// A real scan, and an organized sweep where runs of consecutive points share a voxel and later
// rows return to voxels first seen rows before (the CPU twin's last-voxel shortcut and the
// growth of its cell table), bit for bit.
TEST_F(VoxelDownsampleParityTest, ScansAndSweepsAgreeExactly) {
  const PointCloud bunny = ReadPointCloud(DataPath("stanford_bunny/bun000.ply"));
  PointCloud sweep;
  for (int v = 0; v < 240; ++v) {
    for (int u = 0; u < 320; ++u) {
      const float z = 1.f + 0.3f * std::sin(0.05f * float(u)) * std::cos(0.07f * float(v));
      sweep.points.push_back({(float(u) - 160.f) * z / 260.f, (float(v) - 120.f) * z / 260.f, z});
      sweep.intensities.push_back(float((u * 7 + v * 3) % 255));
    }
  }
  sweep.width = int(sweep.size());
  using Case = std::pair<const PointCloud*, float>;
  for (const auto& [cloud, voxel] :
       {Case(&bunny, 0.002f), Case(&bunny, 0.0005f), Case(&sweep, 0.01f), Case(&sweep, 0.002f)}) {
    const PointCloud a = VoxelDownsample(cpu(), *cloud, voxel);
    const PointCloud b = VoxelDownsample(gpu(), *cloud, voxel);
    ASSERT_EQ(a.size(), b.size()) << "voxel " << voxel;
    EXPECT_GT(a.size(), 2000u) << "voxel " << voxel;
    size_t differ = 0;
    for (size_t v = 0; v < a.size(); ++v) {
      differ += a.points[v] != b.points[v] ||
                (!a.intensities.empty() && a.intensities[v] != b.intensities[v]);
    }
    EXPECT_EQ(differ, 0u) << "voxel " << voxel << ": " << a.size() << " voxels";
  }
}

}  // namespace
}  // namespace vkslam::testing
