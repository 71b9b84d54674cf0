// ICP registration (host/registration/icp_registration.h) and its device term (kernels/icp/icp_terms.h):
// synthetic known transforms on both backends and every method, noise, outliers, partial
// overlap; real scans (Stanford bunny with its registration poses, a Velodyne pair against its
// reference); CPU vs Vulkan parity of the terms and of the results; bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "vkslam/tests/support/test_support.h"
#include "vkslam/host/registration/icp_registration.h"
#include "vkslam/host/io/point_cloud_io.h"
#include "vkslam/kernels/icp/icp_terms.h"
#include "vkslam/kernels/search/spatial_grid.h"

namespace vkslam {
namespace {

using testing::BackendTest;
using testing::Compare;
using testing::PoseError;
using testing::ParityTest;

Eigen::Isometry3d MakePose(const Eigen::Vector3d& axis, double angle_deg, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle_deg * M_PI / 180.0, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

// Points sampled on a scene that constrains all six degrees of freedom: the floor and two walls
// of a 2 m room corner, a box and a sphere standing in it. `seed` picks an independent sampling
// (two clouds of the same scene never share points, as two scans would not).
std::vector<Eigen::Vector3f> SampleScene(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::vector<Eigen::Vector3f> points;
  points.reserve(size_t(count));
  while (int(points.size()) < count) {
    const float a = 2.f * u(rng), b = 2.f * u(rng), pick = u(rng);
    if (pick < 0.25f) {
      points.emplace_back(a, b, 0.f);  // floor z = 0
    } else if (pick < 0.45f) {
      points.emplace_back(a, 0.f, b * 0.75f);  // wall y = 0
    } else if (pick < 0.6f) {
      points.emplace_back(0.f, a, b * 0.75f);  // wall x = 0
    } else if (pick < 0.8f) {
      // Box [1.1, 1.5] x [0.4, 0.9] x [0, 0.6]: a point on one of its five visible faces.
      const int face = int(u(rng) * 5.f);
      const float s = u(rng), t = u(rng);
      const Eigen::Vector3f lo(1.1f, 0.4f, 0.f), hi(1.5f, 0.9f, 0.6f);
      Eigen::Vector3f p = lo + Eigen::Vector3f(s, t, u(rng)).cwiseProduct(hi - lo);
      if (face == 0) p.x() = lo.x();
      if (face == 1) p.x() = hi.x();
      if (face == 2) p.y() = lo.y();
      if (face == 3) p.y() = hi.y();
      if (face == 4) p.z() = hi.z();
      points.push_back(p);
    } else {
      // Sphere of radius 0.25 centred at (0.6, 1.3, 0.35).
      Eigen::Vector3f d(u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f);
      if (d.norm() < 1e-3f) continue;
      points.push_back(Eigen::Vector3f(0.6f, 1.3f, 0.35f) + 0.25f * d.normalized());
    }
  }
  return points;
}

// The scene seen from the source pose: target-frame points mapped by T_target_source^-1.
PointCloud Transformed(const std::vector<Eigen::Vector3f>& points, const Eigen::Isometry3d& T) {
  std::vector<Eigen::Vector3f> out;
  out.reserve(points.size());
  for (const Eigen::Vector3f& p : points) out.push_back((T * p.cast<double>()).cast<float>());
  return MakePointCloud(std::move(out));
}

RegistrationOptions ThreeScales(RegistrationMethod method) {
  RegistrationOptions o;
  o.method = method;
  o.scales = {{0.2f, 0.8f, 30}, {0.08f, 0.25f, 30}, {0.03f, 0.08f, 30}};
  return o;
}

struct SyntheticCase {
  const char* name;
  RegistrationMethod method;
  double rotation_deg;
  Eigen::Vector3d translation;
  float noise_m;
  float outlier_fraction;
  bool partial;
  double max_rotation_error_deg;
  double max_translation_error_m;
};

class IcpSyntheticTest : public BackendTest {};

TEST_P(IcpSyntheticTest, RecoversKnownTransforms) {
  const SyntheticCase cases[] = {
      // Exact geometry, independent samplings: the error is what the samplings allow.
      {"p2l 30 deg", RegistrationMethod::kPointToPlane, 30.0, {0.5, -0.3, 0.2}, 0.f, 0.f, false,
       0.3, 0.01},
      {"p2p 30 deg", RegistrationMethod::kPointToPoint, 30.0, {0.5, -0.3, 0.2}, 0.f, 0.f, false,
       0.5, 0.015},
      {"gicp 30 deg", RegistrationMethod::kGicp, 30.0, {0.5, -0.3, 0.2}, 0.f, 0.f, false, 0.3,
       0.01},
      {"affine 20 deg", RegistrationMethod::kAffine, 20.0, {0.3, 0.2, -0.1}, 0.f, 0.f, false,
       0.3, 0.01},
      {"p2l noise 5 mm", RegistrationMethod::kPointToPlane, 15.0, {0.2, 0.4, 0.1}, 0.005f, 0.f,
       false, 0.4, 0.01},
      {"p2l 20 % outliers", RegistrationMethod::kPointToPlane, 15.0, {0.2, 0.4, 0.1}, 0.002f,
       0.2f, false, 0.4, 0.01},
      {"gicp partial overlap", RegistrationMethod::kGicp, 10.0, {0.3, 0.1, 0.0}, 0.002f, 0.f,
       true, 0.4, 0.01},
  };
  for (const SyntheticCase& c : cases) {
    SCOPED_TRACE(c.name);
    const Eigen::Isometry3d T_true = MakePose({0.3, -0.5, 1.0}, c.rotation_deg, c.translation);
    std::vector<Eigen::Vector3f> target_points = SampleScene(6000, 1);
    std::vector<Eigen::Vector3f> source_scene = SampleScene(6000, 2);
    std::mt19937 rng(7);
    std::normal_distribution<float> noise(0.f, c.noise_m > 0.f ? c.noise_m : 1.f);
    std::uniform_real_distribution<float> u(0.f, 1.f);
    if (c.partial) {  // the source sees x < 1.4, the target y < 1.4: about 60 % overlap
      std::vector<Eigen::Vector3f> kept;
      for (const auto& p : source_scene) if (p.x() < 1.4f) kept.push_back(p);
      source_scene = kept;
      kept.clear();
      for (const auto& p : target_points) if (p.y() < 1.4f) kept.push_back(p);
      target_points = kept;
    }
    for (auto& p : source_scene) {
      if (c.noise_m > 0.f) p += Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
      if (u(rng) < c.outlier_fraction) {
        p = Eigen::Vector3f(u(rng) * 2.5f - 0.25f, u(rng) * 2.5f - 0.25f, u(rng) * 1.2f);
      }
    }
    const PointCloud source = Transformed(source_scene, T_true.inverse());
    const PointCloud target = MakePointCloud(target_points);
    RegistrationOptions o = ThreeScales(c.method);
    if (c.outlier_fraction > 0.f) {
      o.loss = RobustLoss::kHuber;
    }
    const RegistrationResult r = Register(context(), source, target, Eigen::Isometry3d::Identity(), o);
    const PoseError e = Compare(T_true, r.T_target_source);
    std::printf(
        "[ %s %s ] rotation error %.4f deg, translation error %.5f m, %d iterations, "
        "fitness %.3f, RMSE %.5f m, %s\n",
        EnumName(GetParam()), c.name, e.rotation_deg, e.translation_m, r.iterations, r.fitness,
        r.inlier_rmse, r.termination.c_str());
    EXPECT_FALSE(r.failed) << r.termination;
    EXPECT_LT(e.rotation_deg, c.max_rotation_error_deg);
    EXPECT_LT(e.translation_m, c.max_translation_error_m);
  }
}
VKSLAM_INSTANTIATE_BACKENDS(IcpSyntheticTest);

// The term on exactly paired clouds: at the true pose the point-to-point cost is zero and the
// gradient vanishes; at a perturbed pose one Gauss-Newton step from the normal equations lands
// near the truth (the Jacobians are right).
class IcpTermTest : public BackendTest {};

TEST_P(IcpTermTest, GaussNewtonStepFromNormalEquationsReachesTheTruth) {
  const std::vector<Eigen::Vector3f> scene = SampleScene(3000, 3);
  const Eigen::Isometry3d T_true = MakePose({1, 2, 3}, 2.0, {0.01, -0.02, 0.015});
  const PointCloud source = Transformed(scene, T_true.inverse());
  auto grid = std::make_shared<PointGrid>(context(), MakePointCloud(scene), PointGridOptions{0.2f});
  IcpTerm term(context(), source, grid);
  IcpTermOptions o;
  o.metric = IcpMetric::kPointToPoint;
  o.search.max_distance_m = 0.2f;
  const IcpEvaluation at_truth = term.Evaluate(T_true, o);
  EXPECT_EQ(at_truth.equations.count, int64_t(scene.size()));
  EXPECT_LT(at_truth.equations.cost, 1e-9);
  EXPECT_NEAR(at_truth.fitness, 1.0, 1e-12);
  // From a small perturbation the nearest pairs are the true ones (points are >= 1 cm apart
  // only statistically, so allow a few wrong pairs): one step, pairs held fixed.
  const Eigen::Isometry3d T0 = MakePose({0, 1, 0}, 0.05, {0.0005, 0, 0}) * T_true;
  const IcpEvaluation e = term.Evaluate(T0, o);
  const Vector6d delta = e.equations.H.ldlt().solve(-e.equations.g);
  Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
  step.translation() = delta.head<3>();
  const double angle = delta.tail<3>().norm();
  if (angle > 0) step.linear() = Eigen::AngleAxisd(angle, delta.tail<3>() / angle).toRotationMatrix();
  const PoseError before = Compare(T_true, T0);
  const PoseError after = Compare(T_true, step * T0);
  EXPECT_LT(after.rotation_deg, 0.2 * before.rotation_deg);
  EXPECT_LT(after.translation_m, 0.2 * before.translation_m);
}

TEST_P(IcpTermTest, TrimmingAndMedianRejectionDropTheFarthestPairs) {
  const std::vector<Eigen::Vector3f> scene = SampleScene(2000, 4);
  const PointCloud target = MakePointCloud(scene);
  std::vector<Eigen::Vector3f> moved = scene;
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.f, 0.01f);
  for (auto& p : moved) p += Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
  auto grid = std::make_shared<PointGrid>(context(), target, PointGridOptions{0.1f});
  IcpTerm term(context(), MakePointCloud(moved), grid);
  IcpTermOptions o;
  o.metric = IcpMetric::kPointToPoint;
  o.search.max_distance_m = 0.1f;
  const IcpEvaluation all = term.Evaluate(Eigen::Isometry3d::Identity(), o);
  o.trim_fraction = 0.25f;
  const IcpEvaluation trimmed = term.Evaluate(Eigen::Isometry3d::Identity(), o);
  EXPECT_NEAR(double(trimmed.equations.count), 0.75 * double(all.equations.count),
              0.01 * double(all.equations.count));
  EXPECT_LT(trimmed.inlier_rmse, all.inlier_rmse);
  const Correspondences kept = term.LastCorrespondences();
  int64_t kept_count = 0;
  for (int32_t j : kept.target_index) kept_count += j >= 0;
  EXPECT_EQ(kept_count, trimmed.equations.count);
  o.trim_fraction = 0.f;
  o.median_factor = 1.0f;  // keeps the closer half
  const IcpEvaluation median = term.Evaluate(Eigen::Isometry3d::Identity(), o);
  EXPECT_NEAR(double(median.equations.count), 0.5 * double(all.equations.count),
              0.02 * double(all.equations.count));
}
// Pairs given by the caller (the mesh registration's ray casts) go through the same reduction
// as searched ones: the search's own pairs given back reproduce its normal equations bit for
// bit, at the searched pose and held fixed at another.
TEST_P(IcpTermTest, GivenPairsReduceAsTheSearchsOwn) {
  const std::vector<Eigen::Vector3f> scene = SampleScene(3000, 5);
  const Eigen::Isometry3d T_true = MakePose({1, 0, 2}, 3.0, {0.02, 0.01, -0.01});
  const PointCloud source = Transformed(SampleScene(2500, 6), T_true.inverse());
  auto grid = std::make_shared<PointGrid>(context(), MakePointCloud(scene), PointGridOptions{0.1f});
  for (RobustLoss loss : {RobustLoss::kL2, RobustLoss::kCauchy}) {
    IcpTermOptions o;
    o.metric = IcpMetric::kPointToPoint;
    o.loss = loss;
    o.search.max_distance_m = 0.1f;
    IcpTerm searched(context(), source, grid);
    IcpTerm given(context(), source, grid);
    const IcpEvaluation a = searched.Evaluate(Eigen::Isometry3d::Identity(), o);
    const Correspondences pairs = searched.LastCorrespondences();
    const IcpEvaluation b = given.EvaluatePairs(Eigen::Isometry3d::Identity(), pairs.target_index, o);
    ASSERT_GT(a.equations.count, 1000);
    EXPECT_EQ(a.equations.H, b.equations.H);
    EXPECT_EQ(a.equations.g, b.equations.g);
    EXPECT_EQ(a.equations.cost, b.equations.cost);
    EXPECT_EQ(a.equations.count, b.equations.count);
    EXPECT_EQ(a.inlier_rmse, b.inlier_rmse);
    EXPECT_EQ(given.LastCorrespondences().target_index, pairs.target_index);
    const IcpEvaluation a2 = searched.EvaluateWithLastPairs(T_true);
    const IcpEvaluation b2 = given.EvaluateWithLastPairs(T_true);
    EXPECT_EQ(a2.equations.H, b2.equations.H);
    EXPECT_EQ(a2.equations.cost, b2.equations.cost);
  }
  IcpTerm term(context(), source, grid);
  IcpTermOptions p2p;
  p2p.metric = IcpMetric::kPointToPoint;
  std::vector<int32_t> bad(source.size(), -1);
  bad[3] = int32_t(scene.size());
  testing::ExpectError([&] { term.EvaluatePairs(Eigen::Isometry3d::Identity(), bad, p2p); },
                       Error::Category::kInvalidArgument, "target_index[3]");
  bad.pop_back();
  testing::ExpectError([&] { term.EvaluatePairs(Eigen::Isometry3d::Identity(), bad, p2p); },
                       Error::Category::kInvalidArgument, "target indices for");
}
VKSLAM_INSTANTIATE_BACKENDS(IcpTermTest);

// CPU and Vulkan normal equations of the same term (kIcpParityRelative), every metric and
// loss, and the final transforms of whole registrations.
class IcpParityTest : public ParityTest {};

double RelativeDifference(const NormalEquations& a, const NormalEquations& b) {
  const double h = (a.H - b.H).norm() / std::max(1e-30, a.H.norm());
  const double g = (a.g - b.g).norm() / std::max(1e-30, a.g.norm());
  return std::max(h, g);
}

TEST_F(IcpParityTest, NormalEquationsAndResultsMatch) {
  const std::vector<Eigen::Vector3f> scene = SampleScene(4000, 5);
  const Eigen::Isometry3d T_true = MakePose({0.2, 1, 0.1}, 6.0, {0.05, 0.02, -0.03});
  const PointCloud source = Transformed(SampleScene(4000, 6), T_true.inverse());
  const PointCloud target = MakePointCloud(scene);
  for (RegistrationMethod method : {RegistrationMethod::kPointToPoint, RegistrationMethod::kPointToPlane,
                                    RegistrationMethod::kGicp, RegistrationMethod::kAffine}) {
    SCOPED_TRACE(EnumName(method));
    RegistrationOptions o = ThreeScales(method);
    const RegistrationResult a = Register(cpu(), source, target, Eigen::Isometry3d::Identity(), o);
    const RegistrationResult b = Register(gpu(), source, target, Eigen::Isometry3d::Identity(), o);
    const PoseError d = Compare(a.T_target_source, b.T_target_source);
    std::printf("[ parity %s ] CPU vs Vulkan: %.2e deg, %.2e m; iterations %d / %d\n",
                EnumName(method), d.rotation_deg, d.translation_m, a.iterations, b.iterations);
    EXPECT_LT(d.rotation_deg, 1e-3);
    EXPECT_LT(d.translation_m, 1e-5);
    EXPECT_NEAR(a.fitness, b.fitness, 1e-3);
  }
  // The term itself, pair for pair.
  auto grid_cpu = std::make_shared<PointGrid>(cpu(), target, PointGridOptions{0.1f});
  auto grid_gpu = std::make_shared<PointGrid>(gpu(), target, PointGridOptions{0.1f});
  for (RobustLoss loss :
       {RobustLoss::kL2, RobustLoss::kHuber, RobustLoss::kCauchy, RobustLoss::kTukey}) {
    SCOPED_TRACE(EnumName(loss));
    IcpTermOptions o;
    o.metric = IcpMetric::kPointToPoint;
    o.loss = loss;
    o.loss_scale = 0.02f;
    o.search.max_distance_m = 0.1f;
    IcpTerm a(cpu(), source, grid_cpu);
    IcpTerm b(gpu(), source, grid_gpu);
    const IcpEvaluation ea = a.Evaluate(T_true, o);
    const IcpEvaluation eb = b.Evaluate(T_true, o);
    const Correspondences ca = a.LastCorrespondences();
    const Correspondences cb = b.LastCorrespondences();
    size_t mismatches = 0;
    for (size_t i = 0; i < ca.target_index.size(); ++i) mismatches += ca.target_index[i] != cb.target_index[i];
    std::printf("[ parity %s ] pair mismatches %zu of %zu; relative difference %.2e\n",
                EnumName(loss), mismatches, ca.target_index.size(),
                RelativeDifference(ea.equations, eb.equations));
    EXPECT_LE(double(mismatches), 1e-3 * double(ca.target_index.size()));
    EXPECT_EQ(ea.equations.candidates, eb.equations.candidates);
    EXPECT_LT(RelativeDifference(ea.equations, eb.equations), kIcpParityRelative);
    EXPECT_NEAR(ea.equations.cost, eb.equations.cost, kIcpParityRelative * ea.equations.cost);
  }
}

// Real scans. Bundled copies (tests/data/README.md) so CI runs them without ../shared.
Eigen::Isometry3d BunnyPose(const std::string& conf, const std::string& scan) {
  std::ifstream in(conf);
  std::string word;
  for (std::string line; std::getline(in, line);) {
    std::istringstream s(line);
    std::string kind, file;
    double tx, ty, tz, qx, qy, qz, qw;
    if (!(s >> kind >> file >> tx >> ty >> tz >> qx >> qy >> qz >> qw) || kind != "bmesh" ||
        file != scan) {
      continue;
    }
    // p_common = R(q)^T p + t (the folder's README: a quirk of bun.conf).
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix().transpose();
    T.translation() = Eigen::Vector3d(tx, ty, tz);
    return T;
  }
  ADD_FAILURE() << "no bmesh line for " << scan << " in " << conf;
  return Eigen::Isometry3d::Identity();
}

class IcpRealDataTest : public BackendTest {};

TEST_P(IcpRealDataTest, StanfordBunny045To000From10DegreesAnd2Centimetres) {
  const std::string dir = testing::DataPath("stanford_bunny/");
  const PointCloud target = ReadPointCloud(dir + "bun000.ply");
  const PointCloud source = ReadPointCloud(dir + "bun045.ply");
  const Eigen::Isometry3d T_000 = BunnyPose(dir + "bun_subset.conf", "bun000.ply");
  const Eigen::Isometry3d T_045 = BunnyPose(dir + "bun_subset.conf", "bun045.ply");
  const Eigen::Isometry3d T_true = T_000.inverse() * T_045;  // maps bun045 points into bun000
  const Eigen::Isometry3d T_init =
      MakePose({1, 1, 0}, 10.0, Eigen::Vector3d(0.02, 0, 0)) * T_true;
  // Issue 5's bar: rotation <= 1 deg, translation <= 2 mm from this start.
  // (Point-to-point from this start is slower and less accurate, 0.27 deg / 0.29 mm in 66
  // iterations, like Open3D's and PCL's point-to-point: the scans overlap only partly.)
  for (RegistrationMethod method : {RegistrationMethod::kPointToPlane, RegistrationMethod::kGicp}) {
    RegistrationOptions o;
    o.method = method;
    o.scales = {{0.005f, 0.03f, 40}, {0.002f, 0.008f, 40}, {0.f, 0.003f, 40}};
    const RegistrationResult r = Register(context(), source, target, T_init, o);
    const PoseError e = Compare(T_true, r.T_target_source);
    std::printf(
        "[ bunny %s %s ] rotation error %.4f deg, translation error %.3f mm, %d "
        "iterations, fitness %.3f, RMSE %.3f mm, %.0f ms\n",
        EnumName(GetParam()), EnumName(method), e.rotation_deg, e.translation_m * 1e3, r.iterations,
        r.fitness, r.inlier_rmse * 1e3, r.time_ms);
    EXPECT_LT(e.rotation_deg, 1.0) << EnumName(method);
    EXPECT_LT(e.translation_m, 0.002) << EnumName(method);
  }
}

TEST_P(IcpRealDataTest, VelodynePairPointToPlaneAgainstItsReference) {
  const std::string dir = testing::DataPath("velodyne_pair/");
  const PointCloud target = ReadPointCloud(dir + "251370668.pcd");
  const PointCloud source = ReadPointCloud(dir + "251371071.pcd");
  Eigen::Matrix4d m;
  std::ifstream in(dir + "relative.txt");
  for (int i = 0; i < 16; ++i) in >> m(i / 4, i % 4);
  ASSERT_TRUE(in) << "relative.txt";
  Eigen::Isometry3d T_ref = Eigen::Isometry3d::Identity();
  T_ref.linear() = Eigen::Quaterniond(Eigen::Matrix3d(m.topLeftCorner<3, 3>())).normalized().toRotationMatrix();
  T_ref.translation() = m.topRightCorner<3, 1>();
  RegistrationOptions o;
  o.method = RegistrationMethod::kPointToPlane;
  o.scales = {{1.0f, 3.0f, 30}, {0.5f, 1.5f, 30}, {0.25f, 0.75f, 30}};
  o.normal_radius_m = 1.0f;
  const RegistrationResult r = Register(context(), source, target, Eigen::Isometry3d::Identity(), o);
  const PoseError e = Compare(T_ref, r.T_target_source);
  std::printf(
      "[ velodyne %s p2l ] vs reference: %.4f deg, %.4f m, %d iterations, fitness "
      "%.3f, %.0f ms\n",
      EnumName(GetParam()), e.rotation_deg, e.translation_m, r.iterations, r.fitness, r.time_ms);
  // fast_gicp's own acceptance for this pair: < 1 deg and < 5 cm from the reference.
  EXPECT_LT(e.rotation_deg, 1.0);
  EXPECT_LT(e.translation_m, 0.05);
}
VKSLAM_INSTANTIATE_BACKENDS(IcpRealDataTest);

// The scales SuggestRegistrationScales adapts to the clouds (what `vkslam register` takes with no
// scale flags), on every Stanford bunny pair there is: the bundled bun045 -> bun000 and, when
// ../shared/data is here, the six ordered pairs of bun000 / bun045 / bun090 (the raw scans),
// each started 10 deg / 2 cm from its truth (the Stanford registration poses). The bar, 1 deg /
// 2 mm, is the project's bunny acceptance (issue 5, as above): 4 x the scanner's 0.5 mm
// resolution; the truth itself leaves a 0.43 mm median nearest-neighbour distance (the shared
// folder's README). Today's LiDAR-scale fixed defaults (voxels 0.5 / 0.25 m) leave a bunny scan
// one voxel and fail every pair; the old CLI default (no voxel, 0.05 m) is off by 7 to 88 deg on
// the four pairs with bun090.
TEST_P(IcpRealDataTest, AdaptedScalesRegisterEveryBunnyPair) {
  if (testing::kSanitizerBuild && GetParam() == Backend::kVulkan) {
    GTEST_SKIP() << "seven real pairs on lavapipe under the sanitizers: release build only";
  }
  struct Pair {
    std::string dir, source, target;
  };
  std::vector<Pair> pairs = {{testing::DataPath("stanford_bunny/"), "bun045", "bun000"}};
  const char* env = std::getenv("VKSLAM_SHARED_DATA");
  const std::string shared =
      std::string(env != nullptr ? env : VKSLAM_SHARED_DATA_DIR) + "/stanford_bunny_scans/";
  if (std::ifstream(shared + "bun_subset.conf").good()) {
    for (const char* a : {"bun000", "bun045", "bun090"}) {
      for (const char* b : {"bun000", "bun045", "bun090"}) {
        if (std::string(a) != b) pairs.push_back({shared, a, b});
      }
    }
  } else {
    std::printf("[ bunny ] %s is not here: the bundled pair only\n", shared.c_str());
  }
  // 10 deg about a fixed oblique axis, 2 cm along a fixed direction, in the source frame.
  const Eigen::Isometry3d offset = MakePose({1, 2, 3}, 10.0, Eigen::Vector3d(1, -2, 2) * 0.02 / 3);
  for (const Pair& pair : pairs) {
    SCOPED_TRACE(pair.dir + pair.source + " -> " + pair.target);
    const PointCloud source = ReadPointCloud(pair.dir + pair.source + ".ply");
    const PointCloud target = ReadPointCloud(pair.dir + pair.target + ".ply");
    const std::string conf = pair.dir + "bun_subset.conf";
    const Eigen::Isometry3d T_true = BunnyPose(conf, pair.target + ".ply").inverse() *
                                     BunnyPose(conf, pair.source + ".ply");
    const Eigen::Isometry3d T_init = T_true * offset;
    const PoseError start = Compare(T_true, T_init);
    ASSERT_NEAR(start.rotation_deg, 10.0, 1e-9);
    ASSERT_NEAR(start.translation_m, 0.02, 1e-12);
    RegistrationOptions o;
    const SuggestedScales scales = SuggestRegistrationScales(source, target);
    o.scales = scales.scales;
    const RegistrationResult r = Register(context(), source, target, T_init, o);
    const PoseError e = Compare(T_true, r.T_target_source);
    std::printf(
        "[ bunny %s %s -> %s ] spacing %.3f mm, extent %.0f mm, scales %.2f/%.2f mm "
        "and %.2f/%.2f mm: %.4f deg, %.3f mm, %d iterations, %s, %.0f ms\n",
        EnumName(GetParam()), pair.source.c_str(), pair.target.c_str(), scales.spacing_m * 1e3,
        scales.extent_m * 1e3, o.scales[0].voxel_size_m * 1e3, o.scales[0].max_distance_m * 1e3,
        o.scales[1].voxel_size_m * 1e3, o.scales[1].max_distance_m * 1e3, e.rotation_deg,
        e.translation_m * 1e3, r.iterations, EnumName(r.reason), r.time_ms);
    EXPECT_FALSE(r.failed) << r.termination;
    EXPECT_LT(e.rotation_deg, 1.0);
    EXPECT_LT(e.translation_m, 0.002);
  }
}

// The suggestion follows the clouds' units: the same clouds in millimetres give the same
// scales in millimetres (spacing and extent scale alike), and a finer sampling of the same
// surface never gives a coarser voxel.
TEST(SuggestRegistrationScalesTest, ScalesWithTheCloudsAndNamesBadInput) {
  const std::vector<Eigen::Vector3f> scene = SampleScene(4000, 11);
  const PointCloud metres = MakePointCloud(scene);
  std::vector<Eigen::Vector3f> mm_points = scene;
  for (auto& p : mm_points) p *= 1000.f;
  const SuggestedScales a = SuggestRegistrationScales(metres, metres);
  const SuggestedScales b = SuggestRegistrationScales(MakePointCloud(mm_points), metres);
  ASSERT_EQ(a.scales.size(), 2u);
  EXPECT_GT(a.spacing_m, 0.0);
  EXPECT_GT(a.extent_m, 2.8);  // the 2 m room corner's box diagonal
  EXPECT_LT(a.extent_m, 3.5);
  const SuggestedScales mm = SuggestRegistrationScales(MakePointCloud(mm_points),
                                                       MakePointCloud(mm_points));
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_NEAR(mm.scales[i].voxel_size_m, 1000.f * a.scales[i].voxel_size_m,
                1e-3f * mm.scales[i].voxel_size_m);
    EXPECT_NEAR(mm.scales[i].max_distance_m, 1000.f * a.scales[i].max_distance_m,
                1e-3f * mm.scales[i].max_distance_m);
  }
  EXPECT_GE(b.scales[1].voxel_size_m, mm.scales[1].voxel_size_m * 0.999f);  // the larger wins
  EXPECT_LT(a.scales[1].voxel_size_m, a.scales[0].voxel_size_m);  // coarsest first
  EXPECT_GT(a.scales[0].max_distance_m, 3.f * a.scales[0].voxel_size_m);
  testing::ExpectError([&] { SuggestRegistrationScales(PointCloud{}, metres); },
                       Error::Category::kInvalidArgument, "source cloud: is empty");
}

class IcpBadInputTest : public BackendTest {};

TEST_P(IcpBadInputTest, NamesTheProblem) {
  const PointCloud good = MakePointCloud(SampleScene(500, 8));
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  using testing::ExpectError;
  const auto kInvalid = Error::Category::kInvalidArgument;
  ExpectError([&] { Register(context(), PointCloud{}, good, I); }, kInvalid, "source cloud: is empty");
  ExpectError([&] { Register(context(), good, PointCloud{}, I); }, kInvalid, "target cloud: is empty");
  ExpectError([&] { Register(context(), MakePointCloud({Eigen::Vector3f(1, 2, 3)}), good, I); },
              kInvalid, "source cloud: has 1 points, needs at least 3");
  PointCloud nan = good;
  for (auto& p : nan.points) p = Eigen::Vector3f::Constant(NAN);
  ExpectError([&] { Register(context(), nan, good, I); }, kInvalid, "source cloud: point 0 is not finite");
  PointCloud huge = good;
  huge.points[7] = Eigen::Vector3f(3e7f, 0, 0);
  ExpectError([&] { Register(context(), good, huge, I); }, kInvalid, "target cloud: point 7");
  Eigen::Isometry3d bad = I;
  bad.matrix()(0, 0) = 2.0;
  ExpectError([&] { Register(context(), good, good, bad); }, kInvalid, "T_initial");
  RegistrationOptions o;
  o.scales.clear();
  ExpectError([&] { Register(context(), good, good, I, o); }, kInvalid, "scales is empty");
  o.scales = {{0.f, -1.f, 10}};
  ExpectError([&] { Register(context(), good, good, I, o); }, kInvalid, "max_distance_m");
  // Identical clouds: converges at once to the identity.
  const PointCloud copy = good;
  const RegistrationResult same = Register(context(), good, copy, I);
  const PoseError e = Compare(I, same.T_target_source);
  EXPECT_LT(e.rotation_deg, 1e-4);
  EXPECT_LT(e.translation_m, 1e-6);
  EXPECT_NEAR(same.fitness, 1.0, 1e-12);
  EXPECT_TRUE(same.converged);
  EXPECT_TRUE(RegistrationConverged(same.reason)) << EnumName(same.reason);
  EXPECT_EQ(same.scales.back().reason, same.reason);
  EXPECT_GT(same.time_ms, 0.0);
  EXPECT_EQ(good.points, copy.points);  // nothing the caller passed is modified
  // Clouds too far apart for any pair: reported, not thrown.
  const PointCloud far = Transformed(good.points, MakePose({0, 0, 1}, 0, {10, 0, 0}));
  const RegistrationResult none = Register(context(), far, good, I);
  EXPECT_TRUE(none.failed);
  EXPECT_THAT(none.termination, ::testing::HasSubstr("too few pairs"));
  EXPECT_EQ(none.reason, RegistrationTermination::kTooFewPairs);
  // One iteration, then out of iterations: stopped, neither converged nor failed.
  RegistrationOptions one;
  one.scales = {{0.f, 0.2f, 1}};
  const RegistrationResult capped = Register(context(), Transformed(good.points, MakePose({0, 0, 1}, 3, {0.02, 0, 0})), good, I, one);
  EXPECT_EQ(capped.reason, RegistrationTermination::kMaxIterations) << capped.termination;
  EXPECT_FALSE(capped.converged);
  EXPECT_FALSE(capped.failed);
  // A scale downsampled to fewer than 3 points is left out, as failed.
  RegistrationOptions coarse;
  coarse.scales = {{100.f, 0.2f, 5}};
  const RegistrationResult skipped = Register(context(), good, copy, I, coarse);
  EXPECT_EQ(skipped.reason, RegistrationTermination::kScaleSkipped) << skipped.termination;
  EXPECT_TRUE(skipped.failed);
  EXPECT_TRUE(none.T_target_source.isApprox(I));
}
VKSLAM_INSTANTIATE_BACKENDS(IcpBadInputTest);

}  // namespace
}  // namespace vkslam
