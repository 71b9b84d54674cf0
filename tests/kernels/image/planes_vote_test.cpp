// Plane stages 1-3 (kernels/image/planes.h): the sphere vote, the mode assignment and the offset
// classes on a synthetic two-plane map (both backends), and the sphere grid's binning, including
// the CPU vote's fast atan2 at column borders.
#include "vkslam/tests/kernels/image/planes_test_support.h"

#include <random>

namespace vkslam::testing {
namespace {

TEST_P(PlaneStagesTest, TwoPlanesVoteIntoTheirBins) {
  const TwoPlanes s = MakeTwoPlanes(67, 45);  // odd width: packed rows straddle words
  const SphereGrid grid;
  const std::vector<uint32_t> counts = VoteNormalSphere(context(), s.map, grid);
  ASSERT_EQ(counts.size(), size_t(grid.bins()));
  EXPECT_EQ(Sum(counts), uint64_t(s.valid)) << "every valid normal votes once";
  const int left = SphereBinOf(grid, s.n_left), right = SphereBinOf(grid, s.n_right);
  ASSERT_NE(left, right);
  EXPECT_EQ(counts[left], uint32_t(s.valid_left));
  EXPECT_EQ(counts[right], uint32_t(s.valid - s.valid_left));
}

TEST_P(PlaneStagesTest, TwoPlanesEveryPixelGetsItsMode) {
  const TwoPlanes s = MakeTwoPlanes(67, 45);
  const OffsetHistogramRange range;
  // A third mode far from both (90 degrees) must win nothing; the order is deliberate: the
  // right plane's mode comes first, so mode ids are not simply "left = 1".
  const std::vector<Eigen::Vector3f> modes = {s.n_right, s.n_left, Eigen::Vector3f(0, 1, 0)};
  const ModeAssignment a = AssignNormalModes(context(), s.map, modes, Rad(10), range);
  ASSERT_EQ(a.mode.width, 67);
  ASSERT_EQ(a.mode.height, 45);
  ASSERT_EQ(a.offset_counts.size(), modes.size() * size_t(range.bins));
  for (int v = 0; v < 45; ++v) {
    for (int u = 0; u < 67; ++u) {
      const size_t i = size_t(v) * 67 + u;
      const int expected = !s.map.valid[i] ? 0 : (u < 67 / 2 ? 2 : 1);
      ASSERT_EQ(int(a.mode.data[i]), expected) << "pixel (u=" << u << ", v=" << v << ")";
    }
  }
  EXPECT_EQ(Sum(a.offset_counts), uint64_t(s.valid)) << "every assigned pixel votes once";
  const size_t bins = size_t(range.bins);
  EXPECT_EQ(a.offset_counts[0 * bins + OffsetBinOf(s.d_right, range)],
            uint32_t(s.valid - s.valid_left));
  EXPECT_EQ(a.offset_counts[1 * bins + OffsetBinOf(s.d_left, range)], uint32_t(s.valid_left));
  // With a 10 degree limit and no mode near either plane, nothing is assigned.
  const ModeAssignment none =
      AssignNormalModes(context(), s.map, {Eigen::Vector3f(0, 1, 0)}, Rad(10), range);
  EXPECT_EQ(std::count(none.mode.data.begin(), none.mode.data.end(), 0), 67 * 45);
  EXPECT_EQ(Sum(none.offset_counts), 0u);
}

TEST_P(PlaneStagesTest, TwoPlanesOffsetClassesFollowThePeaks) {
  const TwoPlanes s = MakeTwoPlanes(67, 45);
  const std::vector<Eigen::Vector3f> modes = {s.n_left, s.n_right};
  const ModeAssignment a = AssignNormalModes(context(), s.map, modes, Rad(10), {});
  // Peaks: a decoy 0.3 m behind the left plane first, then the true offsets (class 2 and 3).
  const std::vector<OffsetPeak> peaks = {{1, s.d_left + 0.3f}, {1, s.d_left}, {2, s.d_right}};
  const Image<uint16_t> classes =
      AssignOffsetClasses(context(), s.map, a.mode, modes, peaks, DepthTolerance{});
  for (size_t i = 0; i < classes.data.size(); ++i) {
    const int expected = a.mode.data[i] == 0 ? 0 : (a.mode.data[i] == 1 ? 2 : 3);
    ASSERT_EQ(int(classes.data[i]), expected) << "pixel " << i;
  }
  // A peak 5 cm off is beyond the tolerance at ~1.5 m (3 sigma ~ 1.8 cm): no class.
  const Image<uint16_t> far = AssignOffsetClasses(context(), s.map, a.mode, modes,
                                                  {{1, s.d_left + 0.05f}}, DepthTolerance{});
  EXPECT_EQ(std::count(far.data.begin(), far.data.end(), 0), 67 * 45);
}

// ---- backend-free pieces ---------------------------------------------------------------

TEST(PlaneSphereGrid, BinOfBinCentreIsTheBin) {
  for (const SphereGrid grid : {SphereGrid{}, SphereGrid{2, 2}, SphereGrid{7, 13}}) {
    for (int b = 0; b < grid.bins(); ++b) {
      const Eigen::Vector3f c = SphereBinCentre(grid, b);
      ASSERT_NEAR(c.norm(), 1.f, 1e-6f);
      ASSERT_EQ(SphereBinOf(grid, c), b)
          << grid.rows << "x" << grid.cols << " centre " << c.transpose();
    }
  }
}

// The CPU vote bins most normals with an approximate atan2 and the exact one where a column
// border is within reach: the counts must equal SphereBinOf's (the shared function) for
// normals on and a hair either side of every column border, near the azimuth's cut at +-pi,
// at the poles, and random ones.
TEST(PlaneSphereGrid, CpuVotesEqualSphereBinOfEvenAtColumnBorders) {
  ContextOptions quiet;
  quiet.quiet = true;
  Context cpu(Backend::kCpu, quiet);
  const Eigen::Vector3f pole = SphereGridPole();
  // The grid's azimuth axes (planes.glsl): a = n . axis_a, b = n . axis_b, azimuth atan2(b, a).
  const Eigen::Vector3f axis_a(0.70710678f, -0.70710678f, 0.0f);
  const Eigen::Vector3f axis_b(0.40824829f, 0.40824829f, -0.81649658f);
  for (const SphereGrid grid : {SphereGrid{}, SphereGrid{7, 13}, SphereGrid{64, 2048}}) {
    std::vector<Eigen::Vector3f> normals = {pole, -pole, -axis_a, axis_a, axis_b, -axis_b};
    for (int c = 0; c <= grid.cols; ++c) {
      const double border = 2.0 * M_PI * c / grid.cols - M_PI;
      for (double offset : {0.0, 1e-7, -1e-7, 1e-6, -1e-6, 2e-5, -2e-5, 3e-5, -3e-5}) {
        for (double t : {-0.9, 0.0, 0.37, 0.99}) {
          const double az = border + offset, r = std::sqrt(1.0 - t * t);
          const Eigen::Vector3d n =
              r * (std::cos(az) * axis_a.cast<double>() + std::sin(az) * axis_b.cast<double>()) +
              t * pole.cast<double>();
          normals.push_back(n.normalized().cast<float>());
        }
      }
    }
    std::mt19937 rng(7);
    std::normal_distribution<float> g(0.f, 1.f);
    for (int k = 0; k < 20000; ++k)
      normals.push_back(Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized());
    NormalMap map;
    map.width = int(normals.size());
    map.height = 1;
    std::vector<uint32_t> expected(size_t(grid.bins()), 0u);
    for (const Eigen::Vector3f& n : normals) {
      map.points.emplace_back(0.f, 0.f, 1.f, 1.f);
      map.normals.emplace_back(n.x(), n.y(), n.z(), 0.f);
      map.valid.push_back(1);
      ++expected[size_t(SphereBinOf(grid, n))];
    }
    EXPECT_EQ(VoteNormalSphere(cpu, map, grid), expected) << grid.rows << "x" << grid.cols;
  }
}

}  // namespace
}  // namespace vkslam::testing
