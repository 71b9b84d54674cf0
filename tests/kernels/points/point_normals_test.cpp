// EstimatePointNormals / EstimateGicpCovariances: analytic surfaces (plane, sphere, cylinder)
// with and without noise, Eigen::SelfAdjointEigenSolver in double on the same neighbourhoods as
// the accuracy reference, CPU vs Vulkan parity, invariants and bad input. Neighbour lists come
// from a brute-force k-NN written here (the point itself first). Normals are compared by angle.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include "vkslam/tests/support/test_support.h"
#include "vkslam/kernels/points/point_normals.h"

namespace vkslam::testing {
namespace {

using Points = std::vector<Eigen::Vector3f>;
constexpr double kDeg = M_PI / 180.0;

// The k nearest points of each point (itself included, at distance 0), by increasing distance
// then index; -1 padded when N < k.
NeighbourLists BruteForceKnn(const Points& points, int k) {
  NeighbourLists lists;
  lists.k = k;
  lists.indices.assign(points.size() * size_t(k), -1);
  std::vector<std::pair<float, int32_t>> d(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    for (size_t j = 0; j < points.size(); ++j) {
      d[j] = {(points[j] - points[i]).squaredNorm(), int32_t(j)};
    }
    const size_t take = std::min(points.size(), size_t(k));
    std::partial_sort(d.begin(), d.begin() + std::ptrdiff_t(take), d.end());
    for (size_t j = 0; j < take; ++j) lists.indices[i * size_t(k) + j] = d[j].second;
  }
  return lists;
}

double AngleRad3(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const Eigen::Vector3d x = a.cast<double>(), y = b.cast<double>();
  return std::atan2(x.cross(y).norm(), x.dot(y));
}
// Angle between the lines of a and b (sign ignored).
double LineAngleRad(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const Eigen::Vector3d x = a.cast<double>(), y = b.cast<double>();
  return std::atan2(x.cross(y).norm(), std::abs(x.dot(y)));
}

// n points on the plane through `origin` spanned by the orthonormal u, v, uniform in a square of
// side `size`, with Gaussian noise of standard deviation sigma along the normal u x v.
Points PlanePoints(int n, const Eigen::Vector3f& origin, const Eigen::Vector3f& u,
                   const Eigen::Vector3f& v, float size, float sigma, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> uni(-0.5f * size, 0.5f * size);
  std::normal_distribution<float> noise(0.f, 1.f);
  const Eigen::Vector3f normal = u.cross(v);
  Points p;
  for (int i = 0; i < n; ++i)
    p.push_back(origin + uni(rng) * u + uni(rng) * v + sigma * noise(rng) * normal);
  return p;
}

// n points uniform on a sphere, radial noise sigma.
Points SpherePoints(int n, const Eigen::Vector3f& centre, float radius, float sigma,
                    uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> g(0.f, 1.f);
  Points p;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3f dir = Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized();
    p.push_back(centre + (radius + sigma * g(rng)) * dir);
  }
  return p;
}

// n points uniform on a cylinder about the z axis through `centre`, height h, radial noise.
Points CylinderPoints(int n, const Eigen::Vector3f& centre, float radius, float h, float sigma,
                      uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> angle(0.f, 2.f * float(M_PI)), z(-0.5f * h, 0.5f * h);
  std::normal_distribution<float> g(0.f, 1.f);
  Points p;
  for (int i = 0; i < n; ++i) {
    const float a = angle(rng), r = radius + sigma * g(rng);
    p.push_back(centre + Eigen::Vector3f(r * std::cos(a), r * std::sin(a), z(rng)));
  }
  return p;
}

// Double-precision reference on the same neighbourhood: normal (unoriented) and curvature.
struct Reference {
  Eigen::Vector3f normal;
  double curvature;
};
Reference ReferencePca(const Points& points, const NeighbourLists& lists, size_t i) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int count = 0;
  for (int j = 0; j < lists.k; ++j) {
    const int32_t q = lists.indices[i * size_t(lists.k) + size_t(j)];
    if (q < 0) continue;
    mean += points[size_t(q)].cast<double>();
    ++count;
  }
  mean /= count;
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  for (int j = 0; j < lists.k; ++j) {
    const int32_t q = lists.indices[i * size_t(lists.k) + size_t(j)];
    if (q < 0) continue;
    const Eigen::Vector3d d = points[size_t(q)].cast<double>() - mean;
    c += d * d.transpose();
  }
  c /= count;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(c);
  const Eigen::Vector3d l = solver.eigenvalues();
  return {solver.eigenvectors().col(0).cast<float>(), l[0] / l.sum()};
}

bool IsZero(const Eigen::Vector3f& n) { return n.x() == 0.f && n.y() == 0.f && n.z() == 0.f; }

class PointNormalsTest : public BackendTest {};

// Noisy plane (sigma 2 mm over a 1 m patch, 1500 points, k = 20): every normal valid, oriented
// toward the viewpoint, mean angle to the truth under 1.5 deg and worst under 5 deg (measured
// 1.05 and 3.2: the noise over 20 points, not the solver), the double-precision reference
// matched within 1e-3 rad (measured 1e-7). Noise-free: curvature below 1e-6 and normals within
// 0.01 deg.
TEST_P(PointNormalsTest, PlaneNormalsAndCurvature) {
  const Eigen::Vector3f u = Eigen::Vector3f(1, 0.2f, 0).normalized();
  const Eigen::Vector3f v = u.cross(Eigen::Vector3f(0.1f, 0.3f, 1)).normalized();
  const Eigen::Vector3f truth = u.cross(v);
  for (float sigma : {0.f, 0.002f}) {
    const Points p = PlanePoints(1500, Eigen::Vector3f(0.3f, -0.2f, 3.f), u, v, 1.f, sigma, 11);
    const NeighbourLists lists = BruteForceKnn(p, 20);
    PointNormalOptions o;
    o.viewpoint = Eigen::Vector3f(0, 0, 0);
    const PointNormals r = EstimatePointNormals(context(), p, lists, o);
    ASSERT_EQ(r.normals.size(), p.size());
    double worst_truth = 0, mean_truth = 0, worst_reference = 0, worst_curvature_ref = 0;
    double max_curvature = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      ASSERT_FALSE(IsZero(r.normals[i])) << "point " << i;
      EXPECT_NEAR(r.normals[i].norm(), 1.0, 1e-6);
      EXPECT_GE(r.normals[i].dot(o.viewpoint - p[i]), 0.f) << "point " << i;
      worst_truth = std::max(worst_truth, LineAngleRad(r.normals[i], truth));
      mean_truth += LineAngleRad(r.normals[i], truth) / double(p.size());
      const Reference ref = ReferencePca(p, lists, i);
      worst_reference = std::max(worst_reference, LineAngleRad(r.normals[i], ref.normal));
      worst_curvature_ref = std::max(worst_curvature_ref, std::abs(r.curvature[i] - ref.curvature));
      max_curvature = std::max(max_curvature, double(r.curvature[i]));
    }
    std::cout << "[ plane sigma " << sigma << " ] angle to truth mean " << mean_truth / kDeg
              << " max " << worst_truth / kDeg << " deg, to double reference " << worst_reference
              << " rad, curvature max " << max_curvature << " (|diff| to reference "
              << worst_curvature_ref << ")\n";
    EXPECT_LT(worst_reference, 1e-3);
    EXPECT_LT(worst_curvature_ref, 1e-5);
    if (sigma == 0.f) {
      EXPECT_LT(worst_truth, 0.01 * kDeg);
      EXPECT_LT(max_curvature, 1e-6);
    } else {
      EXPECT_LT(mean_truth, 1.5 * kDeg);
      EXPECT_LT(worst_truth, 5.0 * kDeg);
      EXPECT_LT(max_curvature, 0.01);
    }
  }
}

// Sphere (r = 0.5 m at 3 m, 3000 points, k = 15, noise 1 mm) and cylinder (r = 0.3 m): the
// normal's line on average within 1.5 deg of the radial direction, at worst 8 deg (measured 4.5
// and 5.6: noise over ~15 points), the double reference matched within 1e-3 rad, curvature
// above a noise-free plane's 1e-6 by orders, oriented toward the viewpoint at the origin.
TEST_P(PointNormalsTest, SphereAndCylinderNormalsAreRadial) {
  const Eigen::Vector3f c(0.2f, -0.1f, 3.f);
  struct Case {
    const char* name;
    Points points;
    bool cylinder;
  };
  const Case cases[] = {{"sphere", SpherePoints(3000, c, 0.5f, 0.001f, 5), false},
                        {"cylinder", CylinderPoints(3000, c, 0.3f, 1.f, 0.001f, 6), true}};
  for (const Case& s : cases) {
    const NeighbourLists lists = BruteForceKnn(s.points, 15);
    const PointNormals r = EstimatePointNormals(context(), s.points, lists);
    double worst = 0, mean = 0, worst_reference = 0, mean_curvature = 0;
    for (size_t i = 0; i < s.points.size(); ++i) {
      ASSERT_FALSE(IsZero(r.normals[i])) << s.name << " point " << i;
      Eigen::Vector3f radial = s.points[i] - c;
      if (s.cylinder) radial.z() = 0.f;
      worst = std::max(worst, LineAngleRad(r.normals[i], radial.normalized()));
      mean += LineAngleRad(r.normals[i], radial.normalized()) / double(s.points.size());
      worst_reference = std::max(
          worst_reference, LineAngleRad(r.normals[i], ReferencePca(s.points, lists, i).normal));
      EXPECT_GE(r.normals[i].dot(-s.points[i]), 0.f) << s.name << " point " << i;
      mean_curvature += r.curvature[i] / double(s.points.size());
    }
    std::cout << "[ " << s.name << " ] angle to radial mean " << mean / kDeg << " max "
              << worst / kDeg << " deg, to double reference " << worst_reference
              << " rad, mean curvature " << mean_curvature << "\n";
    EXPECT_LT(mean, 1.5 * kDeg) << s.name;
    EXPECT_LT(worst, 8.0 * kDeg) << s.name;
    EXPECT_LT(worst_reference, 1e-3) << s.name;
    EXPECT_GT(mean_curvature, 1e-4) << s.name;
  }
}

// A LiDAR-like patch 70 m away (and one 2 km away): centring on the point keeps the normals as
// accurate as the double reference computed from the same float points.
TEST_P(PointNormalsTest, FarAwayScansKeepPrecision) {
  const Eigen::Vector3f u(0, 1, 0), v(0, 0, 1);
  for (float range : {70.f, 2000.f}) {
    const Points p = PlanePoints(800, Eigen::Vector3f(range, 5.f, -1.f), u, v, 2.f, 0.005f, 3);
    const NeighbourLists lists = BruteForceKnn(p, 12);
    const PointNormals r = EstimatePointNormals(context(), p, lists);
    double worst_reference = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      ASSERT_FALSE(IsZero(r.normals[i]));
      worst_reference =
          std::max(worst_reference, LineAngleRad(r.normals[i], ReferencePca(p, lists, i).normal));
      EXPECT_LT(r.normals[i].x(), 0.f) << "faces the sensor at the origin";
    }
    std::cout << "[ plane at " << range << " m ] max angle to double reference " << worst_reference
              << " rad\n";
    EXPECT_LT(worst_reference, 1e-3) << range;
  }
}

// Orientation follows the viewpoint: a plane z = 0 seen from above and from below.
TEST_P(PointNormalsTest, NormalsFaceTheViewpoint) {
  const Points p = PlanePoints(300, Eigen::Vector3f::Zero(), Eigen::Vector3f::UnitX(),
                               Eigen::Vector3f::UnitY(), 1.f, 0.f, 2);
  const NeighbourLists lists = BruteForceKnn(p, 8);
  for (float side : {1.f, -1.f}) {
    PointNormalOptions o;
    o.viewpoint = Eigen::Vector3f(0.3f, -2.f, 5.f * side);
    const PointNormals r = EstimatePointNormals(context(), p, lists, o);
    for (size_t i = 0; i < p.size(); ++i) {
      EXPECT_LT(AngleRad3(r.normals[i], Eigen::Vector3f(0, 0, side)), 1e-4) << "point " << i;
    }
  }
}

// GICP covariances on a plane (noise 1 mm, k = 10): eigenvalues exactly (epsilon, 1, 1) within
// 1e-4, the epsilon eigenvector along the plane normal (worst 6 deg, measured 3.7: the noise).
TEST_P(PointNormalsTest, GicpCovarianceIsRegularisedPlane) {
  const Eigen::Vector3f u = Eigen::Vector3f(1, 1, 0).normalized(), v(0, 0, 1);
  const Eigen::Vector3f truth = u.cross(v);
  const Points p = PlanePoints(600, Eigen::Vector3f(1, 2, 3), u, v, 1.f, 0.001f, 9);
  const NeighbourLists lists = BruteForceKnn(p, 10);
  for (float epsilon : {1e-3f, 0.1f}) {
    const PointCovariances cov = EstimateGicpCovariances(context(), p, lists, epsilon);
    ASSERT_EQ(cov.upper.size(), p.size());
    double worst_value = 0, worst_axis = 0;
    for (size_t i = 0; i < p.size(); ++i) {
      const Eigen::Matrix3d c = CovarianceMatrix(cov.upper[i]).cast<double>();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(c);
      const Eigen::Vector3d l = solver.eigenvalues();
      worst_value = std::max(
          {worst_value, std::abs(l[0] - epsilon), std::abs(l[1] - 1.0), std::abs(l[2] - 1.0)});
      worst_axis =
          std::max(worst_axis, LineAngleRad(solver.eigenvectors().col(0).cast<float>(), truth));
    }
    EXPECT_LT(worst_value, 1e-4) << "epsilon " << epsilon;
    EXPECT_LT(worst_axis, 6.0 * kDeg) << "epsilon " << epsilon;
  }
}

// Invalid points: too few usable neighbours (padding), collinear neighbourhoods, a lone point.
TEST_P(PointNormalsTest, TooFewOrCollinearNeighboursAreInvalid) {
  Points p = PlanePoints(50, Eigen::Vector3f(0, 0, 2), Eigen::Vector3f::UnitX(),
                         Eigen::Vector3f::UnitY(), 1.f, 0.f, 4);
  // Ten points on a line far from the plane: their neighbourhoods are collinear.
  for (int i = 0; i < 10; ++i) p.push_back(Eigen::Vector3f(10.f + 0.1f * i, 3.f, 1.f));
  NeighbourLists lists = BruteForceKnn(p, 6);
  // Point 0 keeps only itself and one neighbour; point 1 keeps three (the minimum).
  for (int j = 2; j < 6; ++j) lists.indices[size_t(j)] = -1;
  for (int j = 3; j < 6; ++j) lists.indices[6 + size_t(j)] = -1;
  const PointNormals r = EstimatePointNormals(context(), p, lists);
  const PointCovariances cov = EstimateGicpCovariances(context(), p, lists);
  EXPECT_TRUE(IsZero(r.normals[0]));
  EXPECT_EQ(r.curvature[0], 0.f);
  EXPECT_TRUE(cov.upper[0].isZero(0));
  EXPECT_FALSE(IsZero(r.normals[1]));
  for (size_t i = 2; i < 50; ++i) EXPECT_FALSE(IsZero(r.normals[i])) << i;
  for (size_t i = 50; i < p.size(); ++i) {
    EXPECT_TRUE(IsZero(r.normals[i])) << "collinear point " << i;
    EXPECT_TRUE(cov.upper[i].isZero(0)) << "collinear point " << i;
  }
  // One point, k = 3: only itself.
  const PointNormals lone =
      EstimatePointNormals(context(), {Eigen::Vector3f(1, 2, 3)}, NeighbourLists{3, {0, -1, -1}});
  ASSERT_EQ(lone.normals.size(), 1u);
  EXPECT_TRUE(IsZero(lone.normals[0]));
  // Empty input: empty output.
  EXPECT_TRUE(EstimatePointNormals(context(), {}, NeighbourLists{5, {}}).normals.empty());
  EXPECT_TRUE(EstimateGicpCovariances(context(), {}, NeighbourLists{5, {}}).upper.empty());
}

TEST_P(PointNormalsTest, BadInputIsRejected) {
  const Points p = SpherePoints(20, Eigen::Vector3f::Zero(), 1.f, 0.f, 1);
  const NeighbourLists good = BruteForceKnn(p, 5);
  const auto kInvalid = Error::Category::kInvalidArgument;
  ExpectError(
      [&] {
        EstimatePointNormals(context(), p, NeighbourLists{0, {}});
      },
      kInvalid, "k = 0 must be >= 1");
  NeighbourLists short_lists = good;
  short_lists.indices.pop_back();
  ExpectError([&] { EstimatePointNormals(context(), p, short_lists); }, kInvalid,
              "holds 99 indices for 20 points");
  NeighbourLists out_of_range = good;
  out_of_range.indices[7] = 20;
  ExpectError([&] { EstimateGicpCovariances(context(), p, out_of_range); }, kInvalid,
              "neighbour 2 of point 1 is index 20, outside [-1, 20)");
  out_of_range.indices[7] = -2;
  ExpectError([&] { EstimatePointNormals(context(), p, out_of_range); }, kInvalid, "index -2");
  Points nan = p;
  nan[13].y() = std::numeric_limits<float>::quiet_NaN();
  ExpectError([&] { EstimatePointNormals(context(), nan, good); }, kInvalid,
              "point 13 is not finite");
  PointNormalOptions o;
  o.min_neighbours = 6;
  ExpectError([&] { EstimatePointNormals(context(), p, good, o); }, kInvalid,
              "min_neighbours = 6 must be in [3, k = 5]");
  o = {};
  o.viewpoint.x() = std::numeric_limits<float>::infinity();
  ExpectError([&] { EstimatePointNormals(context(), p, good, o); }, kInvalid, "viewpoint");
  ExpectError([&] { EstimateGicpCovariances(context(), p, good, 0.f); }, kInvalid,
              "epsilon = 0 must be in (0, 1]");
}

VKSLAM_INSTANTIATE_BACKENDS(PointNormalsTest);

// CPU vs Vulkan on a mixed cloud (noisy sphere, plane, clutter, padded and collinear lists):
// valid masks equal, normals within kPointNormalParityMaxAngleRad, curvature and covariance
// entries within their tolerances. 2500 points (> 1 group of every shape, not a multiple).
class PointNormalsParityTest : public ParityTest {};

TEST_F(PointNormalsParityTest, CpuAndVulkanAgree) {
  Points p = SpherePoints(1200, Eigen::Vector3f(0, 0, 4), 0.7f, 0.003f, 21);
  const Points plane = PlanePoints(1000, Eigen::Vector3f(2, 0, 4), Eigen::Vector3f::UnitY(),
                                   Eigen::Vector3f::UnitZ(), 1.5f, 0.002f, 22);
  p.insert(p.end(), plane.begin(), plane.end());
  std::mt19937 rng(23);
  std::uniform_real_distribution<float> uni(-3.f, 3.f);
  for (int i = 0; i < 280; ++i) p.push_back(Eigen::Vector3f(uni(rng), uni(rng), 8.f + uni(rng)));
  for (int i = 0; i < 20; ++i) p.push_back(Eigen::Vector3f(-20.f + 0.05f * i, 1.f, 1.f));
  NeighbourLists lists = BruteForceKnn(p, 16);
  for (size_t i = 0; i < p.size(); i += 37) {
    for (int j = 2 + int(i % 13); j < 16; ++j) lists.indices[i * 16 + size_t(j)] = -1;
  }
  PointNormalOptions o;
  o.viewpoint = Eigen::Vector3f(0.5f, 0.5f, -1.f);
  o.min_neighbours = 5;
  const PointNormals a = EstimatePointNormals(cpu(), p, lists, o);
  const PointNormals b = EstimatePointNormals(gpu(), p, lists, o);
  const PointCovariances ca = EstimateGicpCovariances(cpu(), p, lists, 1e-3f, 5);
  const PointCovariances cb = EstimateGicpCovariances(gpu(), p, lists, 1e-3f, 5);
  int valid = 0, identical = 0;
  double worst_angle = 0, worst_curvature = 0, worst_covariance = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    ASSERT_EQ(IsZero(a.normals[i]), IsZero(b.normals[i])) << "valid mask differs at point " << i;
    ASSERT_EQ(ca.upper[i].isZero(0), cb.upper[i].isZero(0)) << "covariance mask at point " << i;
    ASSERT_EQ(IsZero(a.normals[i]), ca.upper[i].isZero(0)) << "normal vs covariance mask " << i;
    if (IsZero(a.normals[i])) continue;
    ++valid;
    identical += a.normals[i] == b.normals[i] && a.curvature[i] == b.curvature[i];
    const double angle = AngleRad3(a.normals[i], b.normals[i]);
    ASSERT_LE(angle, kPointNormalParityMaxAngleRad)
        << "point " << i << ": " << a.normals[i].transpose() << " vs " << b.normals[i].transpose();
    ASSERT_NEAR(a.curvature[i], b.curvature[i], kPointCurvatureParityAbs) << "point " << i;
    const double cov = (ca.upper[i] - cb.upper[i]).cwiseAbs().maxCoeff();
    ASSERT_LE(cov, kGicpCovarianceParityAbs) << "point " << i;
    worst_angle = std::max(worst_angle, angle);
    worst_curvature = std::max(worst_curvature, double(std::abs(a.curvature[i] - b.curvature[i])));
    worst_covariance = std::max(worst_covariance, cov);
  }
  std::cout << "[ parity ] " << valid << " valid of " << p.size() << ", " << identical
            << " bit-identical; max angle " << worst_angle << " rad, curvature " << worst_curvature
            << ", covariance " << worst_covariance << "\n";
  EXPECT_GT(valid, 2000);
  EXPECT_LT(valid, int(p.size()));
}

}  // namespace
}  // namespace vkslam::testing
