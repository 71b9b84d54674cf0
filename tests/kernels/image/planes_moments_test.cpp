// Plane stage 5 (kernels/image/planes.h), segment moments: a brute-force sum (both backends) and
// CPU vs Vulkan on real frames' components, with the fitted planes compared.
#include "vkslam/tests/kernels/image/planes_test_support.h"

#include <Eigen/Eigenvalues>

namespace vkslam::testing {
namespace {

TEST_P(PlaneStagesTest, MomentsEqualABruteForceSum) {
  // Labels in runs, gaps (0) and pixels without a point, which must not count; the sums are
  // compared with a plain double loop (the CPU adds runs first, so only rounding differs; the
  // device sums each row in float about the row's first point, good to about 1e-7).
  const double rel = GetParam() == Backend::kCpu ? 1e-9 : 1e-7;
  const TwoPlanes s = MakeTwoPlanes(37, 23);
  Image<uint16_t> labels(37, 23, 0);
  for (size_t i = 0; i < labels.data.size(); ++i) labels.data[i] = uint16_t((i / 5) % 4);  // 0..3
  const std::vector<SegmentMoments> m = AccumulateSegmentMoments(context(), s.map, labels, 3);
  ASSERT_EQ(m.size(), 4u);
  EXPECT_EQ(m[0].count, 0) << "label 0 is ignored";
  for (int k = 1; k <= 3; ++k) {
    SegmentMoments e;
    for (int v = 0; v < 23; ++v) {
      for (int u = 0; u < 37; ++u) {
        const size_t i = size_t(v) * 37 + u;
        if (labels.data[i] != k || s.map.points[i].w() == 0.f) continue;
        const Eigen::Vector3d p = s.map.points[i].head<3>().cast<double>();
        if (e.count == 0) e.u_min = e.u_max = u, e.v_min = e.v_max = v;
        e.u_min = std::min(e.u_min, u), e.u_max = std::max(e.u_max, u);
        e.v_min = std::min(e.v_min, v), e.v_max = std::max(e.v_max, v);
        ++e.count;
        e.sum += p;
        e.sum_outer += p * p.transpose();
        e.sum_z_cubed += p.z() * p.z() * p.z();
      }
    }
    EXPECT_EQ(m[k].count, e.count) << k;
    EXPECT_LT((m[k].sum - e.sum).norm(), rel * e.sum.norm()) << k;
    EXPECT_LT((m[k].sum_outer - e.sum_outer).norm(), rel * e.sum_outer.norm()) << k;
    EXPECT_NEAR(m[k].sum_z_cubed, e.sum_z_cubed, rel * e.sum_z_cubed) << k;
    EXPECT_EQ(m[k].u_min, e.u_min);
    EXPECT_EQ(m[k].u_max, e.u_max);
    EXPECT_EQ(m[k].v_min, e.v_min);
    EXPECT_EQ(m[k].v_max, e.v_max);
  }
  EXPECT_THROW(AccumulateSegmentMoments(context(), s.map, labels, 2), Error) << "label 3 > count";
}

// Stage 5 on real frames: the device's float row slots against the CPU's double sums, on the
// components of a real frame (uint32 labels, many small segments), at full resolution and at
// level 2, and on a 16-bit image of 3000 labels that makes the device loop over label chunks.
// Counts and bounding boxes are integers and must be equal; sums agree to 1e-6 relative; the
// fitted normal of every segment of >= 100 pixels to 1e-3 rad and its RMS to 1 %.
TEST_F(PlaneStagesParityTest, MomentsOnRealTumFrames) {
  auto compare = [](const std::vector<SegmentMoments>& c, const std::vector<SegmentMoments>& g,
                    const std::string& what) {
    ASSERT_EQ(c.size(), g.size()) << what;
    double worst_sum = 0, worst_outer = 0, worst_z3 = 0, worst_angle = 0, worst_rms = 0;
    size_t fitted = 0;
    for (size_t k = 0; k < c.size(); ++k) {
      ASSERT_EQ(g[k].count, c[k].count) << what << " label " << k;
      if (c[k].count == 0) continue;
      EXPECT_EQ(g[k].u_min, c[k].u_min) << what << " label " << k;
      EXPECT_EQ(g[k].u_max, c[k].u_max) << what << " label " << k;
      EXPECT_EQ(g[k].v_min, c[k].v_min) << what << " label " << k;
      EXPECT_EQ(g[k].v_max, c[k].v_max) << what << " label " << k;
      worst_sum = std::max(worst_sum, (g[k].sum - c[k].sum).norm() / c[k].sum.norm());
      worst_outer =
          std::max(worst_outer, (g[k].sum_outer - c[k].sum_outer).norm() / c[k].sum_outer.norm());
      worst_z3 =
          std::max(worst_z3, std::abs(g[k].sum_z_cubed - c[k].sum_z_cubed) / c[k].sum_z_cubed);
      if (c[k].count < 100) continue;
      auto fit = [](const SegmentMoments& m) {
        const Eigen::Vector3d mean = m.sum / double(m.count);
        const Eigen::Matrix3d scatter = m.sum_outer / double(m.count) - mean * mean.transpose();
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> e(scatter);
        return std::make_pair(Eigen::Vector3d(e.eigenvectors().col(0)),
                              std::sqrt(std::max(e.eigenvalues()(0), 0.0)));
      };
      const auto [nc, rc] = fit(c[k]);
      const auto [ng, rg] = fit(g[k]);
      worst_angle = std::max(worst_angle, std::acos(std::min(1.0, std::abs(nc.dot(ng)))));
      if (rc > 1e-4) worst_rms = std::max(worst_rms, std::abs(rg - rc) / rc);
      ++fitted;
    }
    EXPECT_LE(worst_sum, 1e-6) << what;
    EXPECT_LE(worst_outer, 1e-6) << what;
    EXPECT_LE(worst_z3, 1e-6) << what;
    EXPECT_LE(worst_angle, 1e-3) << what;
    EXPECT_LE(worst_rms, 1e-2) << what;
    std::cout << "[parity] moments " << what << ": " << c.size() - 1 << " labels, " << fitted
              << " fitted | worst relative sum " << worst_sum << ", outer " << worst_outer
              << ", z^3 " << worst_z3 << "; normal " << worst_angle << " rad, rms " << worst_rms
              << "\n";
  };
  for (const std::string& path : TumDepthFramesForThisBuild()) {
    const std::string name = path.substr(path.rfind('/') + 1);
    for (int level : {0, 2}) {
      const LevelClasses at = ClassesAtLevel(path, level);
      const NormalMap& map = at.map;
      const ComponentLabels comps = LabelConnectedComponents(cpu(), at.classes);
      compare(AccumulateSegmentMoments(cpu(), map, comps.labels, comps.count),
              AccumulateSegmentMoments(gpu(), map, comps.labels, comps.count),
              name + " components level " + std::to_string(level));
      if (level != 0) continue;
      Image<uint16_t> many(map.width, map.height, 0);
      for (size_t i = 0; i < many.data.size(); ++i) many.data[i] = uint16_t(1 + (i / 7) % 3000);
      compare(AccumulateSegmentMoments(cpu(), map, many, 3000),
              AccumulateSegmentMoments(gpu(), map, many, 3000), name + " 3000 labels");
      EXPECT_THROW(AccumulateSegmentMoments(gpu(), map, many, 2999), Error) << "label 3000 > count";
    }
  }
}

}  // namespace
}  // namespace vkslam::testing
