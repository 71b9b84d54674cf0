// FindCorrespondences and FindKNearest: against a brute-force double-precision reference on
// random clouds (several cell sizes, points on cell borders, duplicates, sources without
// neighbours), CPU vs Vulkan parity with the mismatch fraction reported, and bad input.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>

#include "vkslam/tests/support/test_support.h"
#include "vkslam/kernels/search/correspondences.h"
#include "vkslam/kernels/icp/icp_terms.h"
#include "vkslam/kernels/search/spatial_grid.h"

namespace vkslam::testing {
namespace {

// A target of n points in a cube of side `extent`: a quarter snapped to the cell lattice (on
// cell borders), a tenth duplicated, the rest uniform; normals random unit, intensities [0, 1].
PointCloud RandomCloud(size_t n, float extent, float cell, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, extent), unit(-1.f, 1.f), i01(0.f, 1.f);
  PointCloud c;
  for (size_t i = 0; i < n; ++i) {
    Eigen::Vector3f p(u(rng), u(rng), u(rng));
    if (i % 4 == 0) p = (p / cell).array().round().matrix() * cell;
    if (i % 10 == 5 && i > 0) p = c.points[i / 2];
    c.points.push_back(p);
    c.normals.push_back(Eigen::Vector3f(unit(rng), unit(rng), unit(rng)).normalized());
    c.intensities.push_back(i01(rng));
  }
  c.width = int(n);
  return c;
}

Eigen::Matrix4f SmallMotion() {
  Eigen::Affine3f T = Eigen::Translation3f(0.01f, -0.02f, 0.015f) *
                      Eigen::AngleAxisf(0.05f, Eigen::Vector3f(1, 2, 3).normalized());
  return T.matrix();
}

struct Reference {
  int index = -1;
  double key = 0, d2 = 0;
};

// Brute force in double: the chosen target, by the header's rules.
Reference BruteForce(const PointCloud& target, const Eigen::Vector3f& ps,
                     const Eigen::Vector3f* ns, const Eigen::Matrix4f& T,
                     const CorrespondenceOptions& o, float* ps_int) {
  const Eigen::Matrix4d Td = T.cast<double>();
  const Eigen::Vector3d q =
      Td.topLeftCorner<3, 3>() * ps.cast<double>() + Td.topRightCorner<3, 1>();
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  if (ns != nullptr) n = Td.topLeftCorner<3, 3>() * ns->cast<double>();
  const double r2 = double(o.max_distance_m) * o.max_distance_m;
  const double cos_max = std::cos(o.max_normal_angle_deg * M_PI / 180.0);
  Reference best;
  for (size_t j = 0; j < target.size(); ++j) {
    const Eigen::Vector3d v = target.points[j].cast<double>() - q;
    const double d2 = v.squaredNorm();
    if (d2 > r2) continue;
    double key = d2;
    if (o.mode == CorrespondenceMode::kNormalShooting) {
      key = std::max(0.0, d2 - std::pow(v.dot(n), 2));
    } else if (o.mode == CorrespondenceMode::kCompatible) {
      if (target.normals[j].cast<double>().dot(n) < cos_max) continue;
      if (ps_int != nullptr &&
          std::abs(target.intensities[j] - *ps_int) > o.max_intensity_difference) {
        continue;
      }
    }
    if (best.index < 0 || key < best.key) best = {int(j), key, d2};
  }
  return best;
}

// A mismatch is acceptable only where float rounding decides: the two keys (or a distance and
// the radius) within a relative epsilon, on a scale of the radius squared.
bool IsTie(double a, double b, double radius2) { return std::abs(a - b) <= 1e-4 * radius2; }

class CorrespondencesTest : public BackendTest {};

TEST_P(CorrespondencesTest, AllModesMatchBruteForce) {
  const Eigen::Matrix4f T = SmallMotion();
  for (float cell : {0.05f, 0.1f, 0.2f}) {
    const PointCloud target = RandomCloud(2000, 10 * cell, cell, 11);
    PointCloud source = RandomCloud(600, 12 * cell, cell, 12);  // some beyond it: no match
    source.points[0] = {50.f, 50.f, 50.f};
    source.points[1] = target.points[3];  // exactly on a target point (after T^-1 it is not)
    const PointGrid grid(context(), target, PointGridOptions{cell});
    for (CorrespondenceMode mode : {CorrespondenceMode::kNearest,
                                    CorrespondenceMode::kNormalShooting,
                                    CorrespondenceMode::kCompatible}) {
      for (float fraction : {4.f, 2.5f, 1.f, 0.5f}) {  // radius in cells: the pruned box search
        CorrespondenceOptions o;
        o.mode = mode;
        o.max_distance_m = cell * fraction;
        o.max_normal_angle_deg = 60.f;
        o.max_intensity_difference = 0.3f;
        const Correspondences c = FindCorrespondences(context(), grid, source, T, o);
        ASSERT_EQ(c.target_index.size(), source.size());
        const double r2 = double(o.max_distance_m) * o.max_distance_m;
        int found = 0, ties = 0;
        for (size_t i = 0; i < source.size(); ++i) {
          float si = source.intensities[i];
          const Reference ref =
              BruteForce(target, source.points[i], &source.normals[i], T, o, &si);
          found += ref.index >= 0;
          if (ref.index == c.target_index[i]) {
            if (ref.index >= 0) EXPECT_NEAR(c.distance2[i], ref.d2, 1e-5 * r2);
            else EXPECT_EQ(c.distance2[i], 0.f);
            continue;
          }
          ++ties;
          // Either side may be "none" only at the radius; otherwise the keys must tie.
          const int j = c.target_index[i];
          if (ref.index < 0 || j < 0) {
            const double d2 = ref.index < 0 ? double(c.distance2[i]) : ref.d2;
            EXPECT_TRUE(IsTie(d2, r2, r2)) << "point " << i << " cell " << cell;
          } else {
            float sj = si;
            CorrespondenceOptions only = o;
            PointCloud one;
            one.points = {target.points[size_t(j)]};
            one.normals = {target.normals[size_t(j)]};
            one.intensities = {target.intensities[size_t(j)]};
            const Reference mine =
                BruteForce(one, source.points[i], &source.normals[i], T, only, &sj);
            EXPECT_TRUE(mine.index == 0 && IsTie(mine.key, ref.key, r2))
                << "point " << i << ": got " << j << ", brute force " << ref.index << " (keys "
                << mine.key << " vs " << ref.key << ")";
          }
        }
        // Random normals and intensities leave about a tenth compatible.
        EXPECT_GT(found, mode == CorrespondenceMode::kCompatible ? 20 : 100)
            << "cell " << cell << " mode " << int(mode);
        EXPECT_LE(ties, 2) << "cell " << cell << " mode " << int(mode);
        EXPECT_EQ(c.target_index[0], -1);
      }
    }
  }
}

// Clouds with colours and no intensities compare their luminance (MatchingIntensities), in the
// search and in an ICP term; intensities, where a cloud has them, take precedence.
TEST_P(CorrespondencesTest, CompatibleComparesColourLuminance) {
  PointCloud target;  // a line of points 1 cm apart, alternately black and white
  for (int j = 0; j < 20; ++j) {
    target.points.emplace_back(0.01f * float(j), 0.f, 0.f);
    const float c = j % 2 == 0 ? 0.f : 1.f;
    target.colours.emplace_back(c, c, c);
    target.normals.emplace_back(0.f, 0.f, 1.f);  // all compatible: only colour decides
  }
  target.width = 20;
  PointCloud source;  // 1 mm from each black point, in a pale blue (luminance 0.94)
  for (int j = 0; j < 20; j += 2) {
    source.points.emplace_back(0.01f * float(j) + 0.001f, 0.002f, 0.f);
    source.colours.emplace_back(0.9f, 0.95f, 1.f);
    source.normals.emplace_back(0.f, 0.f, 1.f);
  }
  source.width = 10;
  auto grid = std::make_shared<PointGrid>(context(), target, PointGridOptions{0.05f});
  CorrespondenceOptions o;
  o.mode = CorrespondenceMode::kCompatible;
  o.max_distance_m = 0.05f;
  o.max_intensity_difference = 0.1f;
  const Eigen::Matrix4f I = Eigen::Matrix4f::Identity();
  const Correspondences by_colour = FindCorrespondences(context(), *grid, source, I, o);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(by_colour.target_index[size_t(i)], 2 * i + 1) << i;
  IcpTerm term(context(), source, grid);
  IcpTermOptions t;
  t.metric = IcpMetric::kPointToPoint;
  t.search = o;
  term.Evaluate(Eigen::Isometry3d::Identity(), t);
  EXPECT_EQ(term.LastCorrespondences().target_index, by_colour.target_index);
  PointCloud dark = source;  // its intensities (0) win over its colours: the black points
  dark.intensities.assign(10, 0.f);
  const Correspondences by_intensity = FindCorrespondences(context(), *grid, dark, I, o);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(by_intensity.target_index[size_t(i)], 2 * i) << i;
  o.max_intensity_difference = INFINITY;  // no test: the nearest
  const Correspondences nearest = FindCorrespondences(context(), *grid, source, I, o);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(nearest.target_index[size_t(i)], 2 * i) << i;
}

TEST_P(CorrespondencesTest, DuplicatesAndTiesGoToTheLowestIndex) {
  // Four copies of one point and two points at equal distance on either side of the query.
  const PointCloud target = MakePointCloud({{0.5f, 0.5f, 0.5f}, {0.1f, 0.f, 0.f},
                                            {0.5f, 0.5f, 0.5f}, {-0.1f, 0.f, 0.f},
                                            {0.5f, 0.5f, 0.5f}, {0.5f, 0.5f, 0.5f}});
  const PointGrid grid(context(), target, PointGridOptions{0.25f});
  const PointCloud source = MakePointCloud({{0.5f, 0.5f, 0.5f}, {0.f, 0.f, 0.f}, {5.f, 5.f, 5.f},
                                            {NAN, 0.f, 0.f}});
  CorrespondenceOptions o;
  o.max_distance_m = 0.25f;
  const Correspondences c =
      FindCorrespondences(context(), grid, source, Eigen::Matrix4f::Identity(), o);
  EXPECT_EQ(c.target_index, (std::vector<int32_t>{0, 1, -1, -1}));
  EXPECT_EQ(c.distance2[0], 0.f);
  EXPECT_FLOAT_EQ(c.distance2[1], 0.01f);
  EXPECT_EQ(c.distance2[2], 0.f);
}

TEST_P(CorrespondencesTest, KNearestMatchesBruteForce) {
  const float cell = 0.05f;
  const PointCloud target = RandomCloud(3000, 0.5f, cell, 21);
  const PointGrid grid(context(), target, PointGridOptions{cell});
  std::vector<Eigen::Vector3f> queries(target.points.begin(), target.points.begin() + 300);
  queries.push_back({9.f, 9.f, 9.f});
  queries.push_back({NAN, 0.f, 0.f});
  for (int k : {1, 8, 30}) {
    for (float radius : {0.03f, 0.05f, 0.2f}) {
      const KNearest knn = FindKNearest(context(), grid, queries, k, radius);
      ASSERT_EQ(knn.indices.size(), queries.size() * size_t(k));
      int ties = 0;
      for (size_t m = 0; m < queries.size(); ++m) {
        std::vector<std::pair<double, int>> all;
        for (size_t j = 0; j < target.size(); ++j) {
          const double d2 =
              (target.points[j].cast<double>() - queries[m].cast<double>()).squaredNorm();
          if (d2 <= double(radius) * radius) all.push_back({d2, int(j)});
        }
        std::sort(all.begin(), all.end());
        for (int e = 0; e < k; ++e) {
          const int got = knn.indices[m * k + size_t(e)];
          const int want = size_t(e) < all.size() ? all[size_t(e)].second : -1;
          if (got == want) continue;
          ++ties;
          const double d_got = got < 0 ? double(radius) * radius : knn.distance2[m * k + size_t(e)];
          const double d_want = want < 0 ? double(radius) * radius : all[size_t(e)].first;
          EXPECT_TRUE(IsTie(d_got, d_want, double(radius) * radius))
              << "query " << m << " entry " << e << ": " << got << " vs " << want;
        }
        if (m < 300) EXPECT_EQ(knn.distance2[m * k], 0.f) << "a grid point finds itself";
      }
      EXPECT_LE(ties, int(knn.indices.size() / 100)) << "k " << k << " radius " << radius;
      for (int e = 0; e < k; ++e) EXPECT_EQ(knn.indices[300 * size_t(k) + size_t(e)], -1);
      for (int e = 0; e < k; ++e) EXPECT_EQ(knn.indices[301 * size_t(k) + size_t(e)], -1);
    }
  }
}

TEST_P(CorrespondencesTest, RefusesBadInput) {
  Context& c = context();
  const PointCloud target = RandomCloud(50, 1.f, 0.1f, 3);
  const PointGrid grid(c, target, PointGridOptions{0.1f});
  const Eigen::Matrix4f I = Eigen::Matrix4f::Identity();
  CorrespondenceOptions o;
  o.max_distance_m = 0.5f;
  ExpectError([&] { FindCorrespondences(c, grid, target, I, o); },
              Error::Category::kInvalidArgument, "max_distance_m = 0.5");
  o.max_distance_m = 0.f;
  ExpectError([&] { FindCorrespondences(c, grid, target, I, o); },
              Error::Category::kInvalidArgument, "max_distance_m = 0");
  o = {};
  o.mode = CorrespondenceMode::kNormalShooting;
  ExpectError([&] { FindCorrespondences(c, grid, MakePointCloud({{0.f, 0.f, 0.f}}), I, o); },
              Error::Category::kInvalidArgument, "no normals");
  o = {};
  o.max_normal_angle_deg = 200.f;
  ExpectError([&] { FindCorrespondences(c, grid, target, I, o); },
              Error::Category::kInvalidArgument, "max_normal_angle_deg");
  o = {};
  PointCloud bad = target;
  bad.normals.pop_back();
  ExpectError([&] { FindCorrespondences(c, grid, bad, I, o); },
              Error::Category::kInvalidArgument, "source cloud: normals holds 49");
  const Correspondences none = FindCorrespondences(c, grid, PointCloud{}, I, o);
  EXPECT_TRUE(none.target_index.empty());
  ExpectError([&] { FindKNearest(c, grid, target.points, 0, 0.1f); },
              Error::Category::kInvalidArgument, "k = 0");
  ExpectError([&] { FindKNearest(c, grid, target.points, 65, 0.1f); },
              Error::Category::kInvalidArgument, "k = 65");
  ExpectError([&] { FindKNearest(c, grid, target.points, 4, 0.41f); },
              Error::Category::kInvalidArgument, "radius_m = 0.41");
  Context& other = SharedContext(c.backend() == Backend::kCpu ? Backend::kVulkan : Backend::kCpu);
  if (SkipReason(Backend::kVulkan).empty()) {
    ExpectError([&] { FindCorrespondences(other, grid, target, I, {}); },
                Error::Category::kInvalidArgument, "the grid was built on the");
  }
}

VKSLAM_INSTANTIATE_BACKENDS(CorrespondencesTest);

class CorrespondencesParityTest : public ParityTest {};

// 20000 targets, 20000 sources, every mode: indices equal except at ties; the mismatch
// fraction is printed and must stay <= 1e-3.
TEST_F(CorrespondencesParityTest, CpuAndVulkanAgree) {
  const float cell = 0.05f;
  const PointCloud target = RandomCloud(20000, 1.f, cell, 31);
  const PointCloud source = RandomCloud(20000, 1.f, cell, 32);
  const PointGrid grid_cpu(cpu(), target, PointGridOptions{cell});
  const PointGrid grid_gpu(gpu(), target, PointGridOptions{cell});
  EXPECT_EQ(grid_cpu.occupied_cells(), grid_gpu.occupied_cells());
  const Eigen::Matrix4f T = SmallMotion();
  for (CorrespondenceMode mode : {CorrespondenceMode::kNearest,
                                  CorrespondenceMode::kNormalShooting,
                                  CorrespondenceMode::kCompatible}) {
    CorrespondenceOptions o;
    o.mode = mode;
    o.max_distance_m = cell;
    o.max_intensity_difference = 0.2f;
    const Correspondences a = FindCorrespondences(cpu(), grid_cpu, source, T, o);
    const Correspondences b = FindCorrespondences(gpu(), grid_gpu, source, T, o);
    size_t mismatches = 0, found = 0;
    for (size_t i = 0; i < source.size(); ++i) {
      found += a.target_index[i] >= 0;
      if (a.target_index[i] == b.target_index[i]) {
        EXPECT_NEAR(a.distance2[i], b.distance2[i], kCorrespondenceParityRelEps * cell * cell);
        continue;
      }
      ++mismatches;
      const double r2 = double(cell) * cell;
      const double da = a.target_index[i] < 0 ? r2 : a.distance2[i];
      const double db = b.target_index[i] < 0 ? r2 : b.distance2[i];
      if (mode != CorrespondenceMode::kNormalShooting) {
        EXPECT_TRUE(IsTie(da, db, r2)) << "point " << i << ": " << a.target_index[i] << " vs "
                                       << b.target_index[i];
      }
    }
    const double fraction = double(mismatches) / double(source.size());
    std::printf("[ parity   ] mode %d: %zu of %zu sources matched, index mismatches %zu (%.2e)\n",
                int(mode), found, source.size(), mismatches, fraction);
    EXPECT_LE(fraction, 1e-3);
  }
  std::vector<Eigen::Vector3f> queries(source.points.begin(), source.points.begin() + 5000);
  const KNearest ka = FindKNearest(cpu(), grid_cpu, queries, 16, 2 * cell);
  const KNearest kb = FindKNearest(gpu(), grid_gpu, queries, 16, 2 * cell);
  size_t knn_mismatches = 0;
  for (size_t e = 0; e < ka.indices.size(); ++e) knn_mismatches += ka.indices[e] != kb.indices[e];
  std::printf("[ parity   ] knn k=16: entry mismatches %zu of %zu\n", knn_mismatches,
              ka.indices.size());
  EXPECT_LE(double(knn_mismatches) / double(ka.indices.size()), 1e-3);
}

}  // namespace
}  // namespace vkslam::testing
