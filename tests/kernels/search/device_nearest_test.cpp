// ICP's device nearest search on both of its structures (IcpTermOptions::device_nearest): the
// device-built grid (correspondence_nearest.comp, what GPUs run) and the host-built tree
// (correspondence_nearest_tree.comp, what a CPU device such as lavapipe runs). Each is run here
// on lavapipe whatever the default, and its warm-started pairs along an ICP path must equal the
// CPU backend's cold search pair for pair.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <fstream>
#include <memory>
#include <ostream>
#include <random>
#include <vector>

#include "vkslam/tests/support/test_support.h"
#include "vkslam/engine/vulkan/vulkan_device.h"
#include "vkslam/host/io/point_cloud_io.h"
#include "vkslam/kernels/search/correspondences.h"
#include "vkslam/kernels/icp/icp_terms.h"
#include "vkslam/kernels/search/spatial_grid.h"

namespace vkslam {

// How GoogleTest prints the parameter.
inline void PrintTo(DeviceNearestStructure s, std::ostream* os) {
  *os << (s == DeviceNearestStructure::kGrid ? "grid" : "tree");
}

namespace {

using testing::SkipReason;

// One Vulkan context, validation on (any message fails the test that caused it); the structure
// is an option of each search.
Context& ValidatedContext() {
  static std::unique_ptr<Context> c;
  if (!c) {
    ContextOptions o;
    o.quiet = true;
    o.enable_validation = true;
    c = std::make_unique<Context>(Backend::kVulkan, o);
  }
  return *c;
}

// The structure follows the option, and kAuto the device type the engine reports.
TEST(DeviceNearestStructure, OptionAndDeviceTypeDecide) {
  Context& cpu = testing::SharedContext(Backend::kCpu);
  for (DeviceNearestStructure s : {DeviceNearestStructure::kAuto, DeviceNearestStructure::kGrid,
                                   DeviceNearestStructure::kTree}) {
    EXPECT_TRUE(NearestSearchWalksTree(cpu, s)) << "the CPU backend always walks the tree";
  }
  VKSLAM_SKIP_UNLESS(Backend::kVulkan);
  Context& gpu = ValidatedContext();
  EXPECT_FALSE(NearestSearchWalksTree(gpu, DeviceNearestStructure::kGrid));
  EXPECT_TRUE(NearestSearchWalksTree(gpu, DeviceNearestStructure::kTree));
  EXPECT_EQ(NearestSearchWalksTree(gpu, DeviceNearestStructure::kAuto),
            gpu.vulkan()->info().type == "cpu")
      << gpu.vulkan()->info().type;
  EXPECT_EQ(NearestSearchWalksTree(gpu),
            NearestSearchWalksTree(gpu, DeviceNearestStructure::kAuto));
}

class DeviceNearestParityTest : public ::testing::TestWithParam<DeviceNearestStructure> {
 protected:
  void SetUp() override { VKSLAM_SKIP_UNLESS(Backend::kVulkan); }
  void TearDown() override {
    if (SkipReason(Backend::kVulkan).empty()) {
      const std::vector<std::string> messages = gpu().validation_messages();
      EXPECT_EQ(messages.size(), checked_messages_) << "validation: " << messages.back();
    }
  }
  Context& gpu() { return ValidatedContext(); }
  Context& cpu() { return testing::SharedContext(Backend::kCpu); }

  // Runs an IcpTerm on the device along `path` and compares every search with the CPU's cold
  // one; returns the pairs found in all.
  size_t ExpectColdAnswers(const PointCloud& source, const PointCloud& target, float radius,
                           const std::vector<Eigen::Isometry3d>& path) {
    checked_messages_ = gpu().validation_messages().size();
    auto grid = std::make_shared<PointGrid>(gpu(), target, PointGridOptions{radius});
    PointGrid cpu_grid(cpu(), target, PointGridOptions{radius});
    IcpTerm term(gpu(), source, grid);
    IcpTermOptions o;
    o.metric = IcpMetric::kPointToPoint;
    o.search.max_distance_m = radius;
    o.device_nearest = GetParam();
    size_t pairs = 0;
    for (size_t k = 0; k < path.size(); ++k) {
      term.Evaluate(path[k], o);
      const Correspondences warm = term.LastCorrespondences();
      const Correspondences cold =
          FindCorrespondences(cpu(), cpu_grid, source, path[k].matrix().cast<float>(), o.search);
      EXPECT_EQ(warm.target_index.size(), cold.target_index.size());
      size_t mismatches = 0;
      for (size_t i = 0; i < cold.target_index.size(); ++i) {
        mismatches += warm.target_index[i] != cold.target_index[i];
        pairs += cold.target_index[i] >= 0;
      }
      EXPECT_EQ(mismatches, 0u) << "pose " << k;
    }
    return pairs;
  }

 private:
  size_t checked_messages_ = 0;
};

// Poses that converge as ICP does (steps halving), jump back and converge again, then repeat.
std::vector<Eigen::Isometry3d> IcpPath(double angle, const Eigen::Vector3d& shift) {
  std::vector<Eigen::Isometry3d> path;
  for (int leg = 0; leg < 2; ++leg) {
    for (int k = 0; k < 10; ++k) {
      const double f = std::pow(0.5, k) * (leg == 0 ? 1.0 : 0.4);
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() =
          Eigen::AngleAxisd(angle * f, Eigen::Vector3d(1, -2, 1).normalized()).toRotationMatrix();
      T.translation() = shift * f;
      path.push_back(T);
    }
  }
  path.push_back(path.back());
  return path;
}

// Points on a wavy sheet, some duplicated (ties go to the lower index).
std::vector<Eigen::Vector3f> Sheet(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < n; ++i) {
    const float x = u(rng), y = u(rng);
    points.emplace_back(x, y, 0.05f * std::sin(9.f * x) * std::cos(7.f * y));
    if (i % 50 == 0) points.push_back(points.back());
  }
  return points;
}

TEST_P(DeviceNearestParityTest, WarmSearchesOnASheetEqualColdCpuSearches) {
  const PointCloud target = MakePointCloud(Sheet(6000, 1));
  std::vector<Eigen::Vector3f> s = Sheet(5000, 2);
  s.emplace_back(3.f, 3.f, 3.f);  // never has a pair
  const PointCloud source = MakePointCloud(std::move(s));
  const size_t pairs =
      ExpectColdAnswers(source, target, 0.06f, IcpPath(0.08, {0.03, -0.02, 0.01}));
  EXPECT_GT(pairs, 21u * 4500u);
}

// Fewer target points than a leaf holds: the tree is a single leaf.
TEST_P(DeviceNearestParityTest, TinyTarget) {
  const PointCloud target = MakePointCloud(Sheet(30, 3));
  const PointCloud source = MakePointCloud(Sheet(500, 4));
  const size_t pairs = ExpectColdAnswers(source, target, 0.3f, IcpPath(0.1, {0.05, 0.0, 0.02}));
  EXPECT_GT(pairs, 21u * 400u);
}

// Hundreds of copies of one point and a few others: every search ends in a tie, which both
// backends must give to the lowest index.
TEST_P(DeviceNearestParityTest, TiesOfCopiedPoints) {
  std::vector<Eigen::Vector3f> t(700, Eigen::Vector3f(0.2f, 0.1f, 0.3f));
  for (int i = 0; i < 20; ++i) t.emplace_back(0.2f + 0.01f * float(i), 0.1f, 0.3f);
  std::vector<Eigen::Vector3f> s;
  for (int i = 0; i < 300; ++i) s.emplace_back(0.2f + 0.0007f * float(i), 0.1005f, 0.3f);
  const size_t pairs = ExpectColdAnswers(MakePointCloud(std::move(s)),
                                         MakePointCloud(std::move(t)), 0.05f,
                                         IcpPath(0.02, {0.002, 0.001, 0.0}));
  EXPECT_GT(pairs, 21u * 250u);
}

// The bundled bunny scans around their ground-truth alignment (started 10 deg and 2 cm off).
TEST_P(DeviceNearestParityTest, BunnyScans) {
  const PointCloud target = ReadPointCloud(testing::DataPath("stanford_bunny/bun000.ply"));
  const PointCloud source0 = ReadPointCloud(testing::DataPath("stanford_bunny/bun045.ply"));
  // bun045 into bun000's frame by the ground truth first, then the ICP path around it.
  std::ifstream in(testing::DataPath("stanford_bunny/bun045_to_bun000_truth.txt"));
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) in >> m(i / 4, i % 4);
  ASSERT_TRUE(in) << "unreadable ground truth";
  Eigen::Isometry3d into;
  into.matrix() = m;
  std::vector<Eigen::Vector3f> moved;
  for (const Eigen::Vector3f& p : source0.points) moved.push_back((into * p.cast<double>()).cast<float>());
  const PointCloud source = MakePointCloud(std::move(moved));
  const size_t pairs =
      ExpectColdAnswers(source, target, 0.02f, IcpPath(10.0 * M_PI / 180.0, {0.02, 0.0, 0.0}));
  EXPECT_GT(pairs, 21u * source.size() / 2);
}

INSTANTIATE_TEST_SUITE_P(Structures, DeviceNearestParityTest,
                         ::testing::Values(DeviceNearestStructure::kGrid,
                                           DeviceNearestStructure::kTree),
                         [](const ::testing::TestParamInfo<DeviceNearestStructure>& info) {
                           return std::string(info.param == DeviceNearestStructure::kGrid
                                                  ? "Grid"
                                                  : "Tree");
                         });

}  // namespace
}  // namespace vkslam
