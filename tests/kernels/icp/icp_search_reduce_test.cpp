// The CPU shortcuts of an ICP iteration against their plain definitions:
// - the CPU reduction keeps AddIcpPair's sums as an outer-product accumulator: it must give the
//   very bits of the shader's AddIcpPair loop (shaders/common/icp.glsl) for every metric;
// - the CPU nearest search of IcpTerm::Evaluate starts from the last pairs and certifies most of
//   them without searching: along an ICP-like path of poses it must give exactly what a cold
//   search gives, on both backends.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <random>
#include <vector>

#include "vkslam/tests/support/test_support.h"
#include "vkslam/kernels/search/correspondences.h"
#include "vkslam/kernels/icp/icp_terms_backends.h"
#include "vkslam/kernels/core/normal_equations_internal.h"
#include "vkslam/kernels/search/spatial_grid.h"

namespace vkslam {
namespace shader {
namespace {
#include "vkslam/shaders/common/icp.glsl"
}  // namespace
}  // namespace shader

namespace {

Eigen::Vector4f Random4(std::mt19937& rng, float scale, float w) {
  std::uniform_real_distribution<float> u(-scale, scale);
  return Eigen::Vector4f(u(rng), u(rng), u(rng), w);
}

// The shader's reduction written out: AddIcpPair per point in blocks, blocks summed in double.
NormalEquations ShaderReduction(const IcpTerm::Storage& s, const shader::IcpPush& u,
                                double* inlier_d2) {
  using shader::vec3;
  auto xyz = [](const Eigen::Vector4f& v) { return vec3(v.x(), v.y(), v.z()); };
  auto v4 = [](const Eigen::Vector4f& v) { return shader::vec4(v.x(), v.y(), v.z(), v.w()); };
  const int n = int(s.source_points.size());
  double total[32] = {};
  for (int begin = 0; begin < n; begin += internal::kIcpPointsPerGroup) {
    shader::NormalSums sum = shader::ZeroSums();
    for (int i = begin; i < std::min(n, begin + internal::kIcpPointsPerGroup); ++i) {
      const int j = s.pairs[size_t(i)];
      const int jj = j >= 0 ? j : 0;
      shader::mat3 cs(0.0f), ct(0.0f);
      if (u.mode.x == 2 && j >= 0) {
        cs = shader::SymmetricFromPacked(v4(s.source_covariances[2 * i]),
                                         v4(s.source_covariances[2 * i + 1]));
        ct = shader::SymmetricFromPacked(v4(s.target_covariances[2 * jj]),
                                         v4(s.target_covariances[2 * jj + 1]));
      }
      const vec3 ns = u.mode.z == 1 ? xyz(s.source_normals[i]) : vec3(0.0f);
      const vec3 nt = (u.mode.x == 1 || u.mode.z == 1) && j >= 0 ? xyz(s.target_normals[jj])
                                                                 : vec3(0.0f);
      sum = shader::AddIcpPair(sum, shader::IcpPairTerm(xyz(s.source_points[i]), ns, cs,
                                                        xyz(s.target_points[jj]), nt, ct,
                                                        j >= 0, u));
    }
    internal::AddNormalSums(sum, total);
  }
  *inlier_d2 = total[30];
  return internal::UnpackNormalSums(total);
}

TEST(IcpCpuReductionTest, EqualsTheShaderSumsBitForBit) {
  std::mt19937 rng(11);
  IcpTerm::Storage s;
  const int n = 2500, m = 900;  // more than two shader blocks
  std::uniform_int_distribution<int> pick(-m / 4, m - 1);  // about 20 % without a pair
  for (int i = 0; i < n; ++i) {
    s.source_points.push_back(Random4(rng, 1.f, 1.f));
    s.source_normals.push_back(Random4(rng, 1.f, 0.f).normalized());
    s.pairs.push_back(std::max(pick(rng), -1));
  }
  for (int j = 0; j < m; ++j) {
    s.target_points.push_back(Random4(rng, 1.f, 1.f));
    s.target_normals.push_back(Random4(rng, 1.f, 0.f).normalized());
  }
  // Covariances (xx xy xz yy | yz zz 0 0) of A A^T + 0.01 I: positive definite.
  auto covariances = [&](int count, std::vector<Eigen::Vector4f>* out) {
    for (int i = 0; i < count; ++i) {
      Eigen::Matrix3f a = Eigen::Matrix3f::Random() * 0.1f;
      const Eigen::Matrix3f c = a * a.transpose() + 0.01f * Eigen::Matrix3f::Identity();
      out->emplace_back(c(0, 0), c(0, 1), c(0, 2), c(1, 1));
      out->emplace_back(c(1, 2), c(2, 2), 0.f, 0.f);
    }
  };
  covariances(n, &s.source_covariances);
  covariances(m, &s.target_covariances);
  const Eigen::Matrix3f R =
      Eigen::AngleAxisf(0.3f, Eigen::Vector3f(1, 2, 3).normalized()).toRotationMatrix();
  for (int metric = 0; metric < 3; ++metric) {
    for (int variant = 0; variant < 8; ++variant) {  // 4 losses, with and without the normal test
      const int loss = variant / 2, normal_test = variant % 2;
      shader::IcpPush u{};
      u.T_target_source.row0 = shader::vec4(R(0, 0), R(0, 1), R(0, 2), 0.1f);
      u.T_target_source.row1 = shader::vec4(R(1, 0), R(1, 1), R(1, 2), -0.2f);
      u.T_target_source.row2 = shader::vec4(R(2, 0), R(2, 1), R(2, 2), 0.05f);
      u.counts = shader::ivec4(n, internal::kIcpPointsPerGroup, 0, 0);
      u.mode = shader::ivec4(metric, loss, normal_test, 0);
      u.limits = shader::vec4(0.5f, 3.0f, 0.2f, 3.0f);  // some pairs fail the distance test
      double got_d2 = 0, want_d2 = 0;
      const NormalEquations got = internal::ReduceIcpCpu(s, u, 2, &got_d2);
      const NormalEquations want = ShaderReduction(s, u, &want_d2);
      SCOPED_TRACE("metric " + std::to_string(metric) + ", loss " + std::to_string(loss) +
                   ", normal test " + std::to_string(normal_test));
      EXPECT_GT(want.count, n / 10);
      EXPECT_LT(want.count, n);
      EXPECT_EQ(got.count, want.count);
      EXPECT_EQ(got.candidates, want.candidates);
      EXPECT_EQ(got.cost, want.cost);
      EXPECT_EQ(got_d2, want_d2);
      EXPECT_TRUE(got.H == want.H) << "max |dH| " << (got.H - want.H).cwiseAbs().maxCoeff();
      EXPECT_TRUE(got.g == want.g) << "max |dg| " << (got.g - want.g).cwiseAbs().maxCoeff();
    }
  }
}

// A sampled surface with structure at several scales (a wavy floor, a wall, a ball), and the
// same surface sampled again independently for the source.
std::vector<Eigen::Vector3f> Surface(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::vector<Eigen::Vector3f> points;
  while (int(points.size()) < count) {
    const float a = 2.f * u(rng), b = 2.f * u(rng), pick = u(rng);
    if (pick < 0.5f) {
      points.emplace_back(a, b, 0.05f * std::sin(4.f * a) * std::cos(3.f * b));
    } else if (pick < 0.75f) {
      points.emplace_back(a, 0.f, 0.6f * b);
    } else {
      Eigen::Vector3f d(u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f);
      if (d.norm() < 1e-3f) continue;
      points.push_back(Eigen::Vector3f(1.2f, 1.0f, 0.3f) + 0.3f * d.normalized());
    }
  }
  return points;
}

using testing::ExpectError;

class IcpWarmSearchTest : public testing::BackendTest {};

TEST_P(IcpWarmSearchTest, SearchesAlongAnIcpPathEqualColdSearches) {
  const PointCloud target = MakePointCloud(Surface(6000, 1));
  const PointCloud source = MakePointCloud(Surface(5000, 2));
  auto grid = std::make_shared<PointGrid>(context(), target, PointGridOptions{0.08f});
  IcpTerm term(context(), source, grid);
  IcpTermOptions o;
  o.metric = IcpMetric::kPointToPoint;
  o.search.max_distance_m = 0.08f;
  // A path that converges as ICP does (steps shrinking by half), then jumps back and converges
  // again, and one pose evaluated twice (zero motion).
  std::vector<Eigen::Isometry3d> path;
  for (int leg = 0; leg < 2; ++leg) {
    for (int k = 0; k < 12; ++k) {
      const double f = std::pow(0.5, k) * (leg == 0 ? 1.0 : 0.4);
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = Eigen::AngleAxisd(0.06 * f, Eigen::Vector3d(1, -2, 1).normalized())
                       .toRotationMatrix();
      T.translation() = Eigen::Vector3d(0.03, -0.02, 0.01) * f;
      path.push_back(T);
    }
  }
  path.push_back(path.back());
  size_t pairs = 0;
  for (size_t k = 0; k < path.size(); ++k) {
    term.Evaluate(path[k], o);
    const Correspondences warm = term.LastCorrespondences();
    const Correspondences cold =
        FindCorrespondences(context(), *grid, source, path[k].matrix().cast<float>(), o.search);
    ASSERT_EQ(warm.target_index.size(), cold.target_index.size());
    size_t mismatches = 0;
    for (size_t i = 0; i < cold.target_index.size(); ++i) {
      mismatches += warm.target_index[i] != cold.target_index[i];
      pairs += cold.target_index[i] >= 0;
    }
    EXPECT_EQ(mismatches, 0u) << "pose " << k;
  }
  EXPECT_GT(pairs, path.size() * 4000);  // the clouds overlap: most points have a pair
}

// A pair that trimming drops, while Ceres' fixed-pair evaluations run, must not vanish from the
// next search: the target points here are each alone within the radius of their source point
// (a far-off sparse row), so a search bound that leaves the dropped pair's point out would
// certify that nothing is within the radius.
TEST_P(IcpWarmSearchTest, PairsDroppedByTrimmingAreSearchedAgain) {
  std::vector<Eigen::Vector3f> target_points = Surface(6000, 1);
  std::vector<Eigen::Vector3f> source_points = Surface(5000, 2);
  // Source points at cell centres (cells of 0.08 m), each 0.075 m from its target point: every
  // cell next to the query's is nearer than that pair, so the search visits all of them, finds
  // them empty, and bounds every other point by the next ring, beyond the radius.
  for (int k = 0; k < 40; ++k) {
    const Eigen::Vector3f centre(0.08f * (63.5f + 6.f * float(k)), 0.08f * 63.5f, 0.08f * 63.5f);
    source_points.push_back(centre);
    target_points.push_back(centre - Eigen::Vector3f(0.f, 0.f, 0.075f));
  }
  const PointCloud target = MakePointCloud(std::move(target_points));
  const PointCloud source = MakePointCloud(std::move(source_points));
  auto grid = std::make_shared<PointGrid>(context(), target, PointGridOptions{0.08f});
  IcpTerm term(context(), source, grid);
  IcpTermOptions o;
  o.metric = IcpMetric::kPointToPoint;
  o.search.max_distance_m = 0.08f;
  o.trim_fraction = 0.05f;  // the 40 far pairs are among the longest
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int k = 0; k < 4; ++k) {
    T.translation() = Eigen::Vector3d(0.0, 0.0, -0.0005 * k);
    const IcpEvaluation e = term.Evaluate(T, o);
    term.EvaluateWithLastPairs(T);
    const Correspondences cold =
        FindCorrespondences(context(), *grid, source, T.matrix().cast<float>(), o.search);
    size_t cold_found = 0;
    for (int32_t j : cold.target_index) cold_found += j >= 0;
    EXPECT_EQ(e.found, cold_found) << "evaluation " << k;
  }
}
TEST_P(IcpWarmSearchTest, RefusesOptionsOutsideTheirRangesNamingTheField) {
  const PointCloud cloud = MakePointCloud(Surface(500, 3));
  auto grid = std::make_shared<PointGrid>(context(), cloud, PointGridOptions{0.08f});
  IcpTerm term(context(), cloud, grid);
  IcpTermOptions o;
  o.metric = IcpMetric::kPointToPoint;
  o.search.max_distance_m = 0.08f;
  EXPECT_EQ(o.Validate(), "");
  EXPECT_EQ(IcpTermOptions().Validate(), "");
  o.loss = RobustLoss::kStudentT;  // the one RGB-D loss ICP does not implement
  EXPECT_EQ(o.Validate(),
            "IcpTermOptions::loss = student-t is not one ICP implements (l2, huber, cauchy or "
            "tukey)");
  ExpectError([&] { term.Evaluate(Eigen::Isometry3d::Identity(), o); },
              Error::Category::kInvalidArgument, "IcpTermOptions::loss = student-t");
  o.loss = RobustLoss::kCauchy;
  o.loss_scale = std::nanf("");
  EXPECT_EQ(o.Validate(), "IcpTermOptions::loss_scale = nan must be finite and > 0");
  o.loss_scale = 0.05f;
  o.search.max_normal_angle_deg = 181.f;
  EXPECT_EQ(o.Validate(), "IcpTermOptions::search.max_normal_angle_deg = 181 must be in [0, 180]");
  o.search.max_normal_angle_deg = 30.f;
  EXPECT_EQ(o.Validate(), "");
  EXPECT_NO_THROW(term.Evaluate(Eigen::Isometry3d::Identity(), o));
}

VKSLAM_INSTANTIATE_BACKENDS(IcpWarmSearchTest);

}  // namespace
}  // namespace vkslam
