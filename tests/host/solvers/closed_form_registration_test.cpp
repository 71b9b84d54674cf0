// Closed-form registration (host/solvers/closed_form_registration.h): exact recovery of known random
// transforms, agreement with Eigen::umeyama, noise, weights, scale, degenerate configurations and
// bad input. Host-only (no backend).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "vkslam/tests/support/test_support.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/solvers/closed_form_registration.h"

namespace vkslam::testing {
namespace {

using Points = std::vector<Eigen::Vector3d>;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// A rotation by up to max_angle_rad about a uniformly drawn axis, a translation with each
// coordinate up to max_translation in size.
Eigen::Isometry3d RandomPose(std::mt19937& rng, double max_angle_rad, double max_translation) {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Eigen::Vector3d axis(normal(rng), normal(rng), normal(rng));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(max_angle_rad * unit(rng), axis.normalized()).toRotationMatrix();
  for (int k = 0; k < 3; ++k) T.translation()(k) = max_translation * (2.0 * unit(rng) - 1.0);
  return T;
}

Points RandomPoints(std::mt19937& rng, size_t count, double half_extent) {
  std::uniform_real_distribution<double> u(-half_extent, half_extent);
  Points out(count);
  for (Eigen::Vector3d& p : out) p = Eigen::Vector3d(u(rng), u(rng), u(rng));
  return out;
}

Points RandomUnitVectors(std::mt19937& rng, size_t count) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Points out(count);
  for (Eigen::Vector3d& n : out)
    n = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
  return out;
}

Points Apply(const Eigen::Isometry3d& T, const Points& points, double scale = 1.0) {
  Points out;
  for (const Eigen::Vector3d& p : points) out.push_back(scale * (T.linear() * p) + T.translation());
  return out;
}

// Pose difference as the style guide compares poses: angle and translation of T_a^-1 T_b.
double AngleBetween(const Eigen::Matrix3d& r_a, const Eigen::Matrix3d& r_b) {
  return RotationAngleDeg(r_a.transpose() * r_b) * M_PI / 180.0;
}
double TranslationBetween(const Eigen::Isometry3d& T_a, const Eigen::Isometry3d& T_b) {
  return (T_a.inverse() * T_b).translation().norm();
}

Eigen::Matrix<double, 3, Eigen::Dynamic> ToMatrix(const Points& p) {
  Eigen::Matrix<double, 3, Eigen::Dynamic> m(3, p.size());
  for (size_t i = 0; i < p.size(); ++i) m.col(Eigen::Index(i)) = p[i];
  return m;
}

double RigidCost(const Points& a, const Points& b, const std::vector<double>& w,
                 const Eigen::Isometry3d& T) {
  double c = 0.0;
  for (size_t i = 0; i < a.size(); ++i) c += w[i] * (T * a[i] - b[i]).squaredNorm();
  return c;
}

TEST(ClosedFormRegistrationRigid, RecoversRandomTransformsExactly) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Isometry3d T_true = RandomPose(rng, 30 * kDeg, 1.0);
    const Points a = RandomPoints(rng, 3 + size_t(trial) * 7, 1.0);
    const RigidFit fit = FitRigidPointToPoint(a, Apply(T_true, a));
    EXPECT_FALSE(fit.degenerate) << "trial " << trial;
    EXPECT_LT(AngleBetween(fit.T.linear(), T_true.linear()), 1e-9) << "trial " << trial;
    EXPECT_LT(TranslationBetween(fit.T, T_true), 1e-9) << "trial " << trial;
    EXPECT_LT(fit.rmse, 1e-9);
    EXPECT_EQ(fit.scale, 1.0);
    EXPECT_NEAR(fit.T.linear().determinant(), 1.0, 1e-12);
  }
}

// Unweighted, noisy: the same minimiser as Eigen's own Umeyama implementation, with and
// without scale. Noise of 5 mm on 1 m clouds: rmse close to sqrt(3) * 5 mm.
TEST(ClosedFormRegistrationRigid, MatchesEigenUmeyamaOnNoisyData) {
  std::mt19937 rng(12);
  std::normal_distribution<double> noise(0.0, 0.005);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::Isometry3d T_true = RandomPose(rng, 30 * kDeg, 1.0);
    const Points a = RandomPoints(rng, 2000, 1.0);
    const double scale_true = trial % 2 ? 1.0 : 0.5 + 0.15 * trial;
    Points b = Apply(T_true, a, scale_true);
    for (Eigen::Vector3d& p : b) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    for (bool with_scale : {false, true}) {
      const RigidFit fit = FitRigidPointToPoint(a, b, nullptr, with_scale);
      const Eigen::Matrix4d eigen = Eigen::umeyama(ToMatrix(a), ToMatrix(b), with_scale);
      const double eigen_scale = std::cbrt(eigen.topLeftCorner<3, 3>().determinant());
      const Eigen::Matrix3d eigen_R = eigen.topLeftCorner<3, 3>() / eigen_scale;
      EXPECT_LT(AngleBetween(fit.T.linear(), eigen_R), 1e-12) << "trial " << trial;
      EXPECT_LT((fit.T.translation() - eigen.topRightCorner<3, 1>()).norm(), 1e-12);
      EXPECT_NEAR(fit.scale, eigen_scale, 1e-12);
      if (with_scale || scale_true == 1.0) {
        EXPECT_LT(AngleBetween(fit.T.linear(), T_true.linear()), 0.05 * kDeg);
        EXPECT_NEAR(fit.rmse, std::sqrt(3.0) * 0.005, 0.0005) << "trial " << trial;
      }
    }
  }
}

TEST(ClosedFormRegistrationRigid, RecoversScaleExactly) {
  std::mt19937 rng(13);
  for (double scale : {1e-3, 0.25, 1.0, 3.0, 1e3}) {
    const Eigen::Isometry3d T_true = RandomPose(rng, 30 * kDeg, 1.0);
    const Points a = RandomPoints(rng, 50, 1.0);
    const RigidFit fit = FitRigidPointToPoint(a, Apply(T_true, a, scale), nullptr, true);
    EXPECT_NEAR(fit.scale, scale, 1e-12 * scale);
    EXPECT_LT(AngleBetween(fit.T.linear(), T_true.linear()), 1e-9) << "scale " << scale;
    EXPECT_LT((fit.T.translation() - T_true.translation()).norm(), 1e-9 * std::max(1.0, scale));
    EXPECT_FALSE(fit.degenerate);
  }
}

// Outliers of weight 0 are skipped, so the result is bit for bit the fit of the inliers alone.
TEST(ClosedFormRegistrationRigid, ZeroWeightsAreIgnoredExactly) {
  std::mt19937 rng(14);
  std::normal_distribution<double> noise(0.0, 0.002);
  const Eigen::Isometry3d T_true = RandomPose(rng, 30 * kDeg, 1.0);
  const Points a = RandomPoints(rng, 500, 1.0);
  Points b = Apply(T_true, a);
  for (Eigen::Vector3d& p : b) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  std::uniform_real_distribution<double> u(0.5, 2.0);
  std::vector<double> w(a.size());
  Points a_in, b_in;
  std::vector<double> w_in;
  for (size_t i = 0; i < a.size(); ++i) {
    if (i % 3 == 0) {
      w[i] = 0.0;
      b[i] += Eigen::Vector3d(5.0, -3.0, 7.0);  // gross outlier
    } else {
      w[i] = u(rng);
      a_in.push_back(a[i]);
      b_in.push_back(b[i]);
      w_in.push_back(w[i]);
    }
  }
  for (bool with_scale : {false, true}) {
    const RigidFit all = FitRigidPointToPoint(a, b, &w, with_scale);
    const RigidFit in = FitRigidPointToPoint(a_in, b_in, &w_in, with_scale);
    EXPECT_EQ(all.T.matrix(), in.T.matrix());
    EXPECT_EQ(all.scale, in.scale);
    EXPECT_EQ(all.rmse, in.rmse);
    EXPECT_LT(AngleBetween(all.T.linear(), T_true.linear()), 0.1 * kDeg);
  }
}

// An integer weight k is the same as repeating the pair k times (checked against
// Eigen::umeyama on the repeated pairs), and the weighted fit is a stationary point of the
// weighted cost.
TEST(ClosedFormRegistrationRigid, WeightsActAsRepetitions) {
  std::mt19937 rng(15);
  std::normal_distribution<double> noise(0.0, 0.02);
  std::uniform_int_distribution<int> count(1, 4);
  const Eigen::Isometry3d T_true = RandomPose(rng, 30 * kDeg, 1.0);
  const Points a = RandomPoints(rng, 200, 1.0);
  Points b = Apply(T_true, a);
  for (Eigen::Vector3d& p : b) p += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  std::vector<double> w;
  Points a_rep, b_rep;
  for (size_t i = 0; i < a.size(); ++i) {
    const int k = count(rng);
    w.push_back(k);
    for (int r = 0; r < k; ++r) {
      a_rep.push_back(a[i]);
      b_rep.push_back(b[i]);
    }
  }
  const RigidFit fit = FitRigidPointToPoint(a, b, &w);
  const Eigen::Matrix4d ref = Eigen::umeyama(ToMatrix(a_rep), ToMatrix(b_rep), false);
  EXPECT_LT((fit.T.matrix() - ref).norm(), 1e-12);

  std::vector<double> w_scaled = w;
  for (double& x : w_scaled) x *= 1e-3;
  const RigidFit scaled = FitRigidPointToPoint(a, b, &w_scaled);
  EXPECT_LT((scaled.T.matrix() - fit.T.matrix()).norm(), 1e-12);
  EXPECT_NEAR(scaled.rmse, fit.rmse, 1e-12);

  // Small rotations and translations about the optimum only increase the weighted cost.
  const double best = RigidCost(a, b, w, fit.T);
  for (int k = 0; k < 6; ++k) {
    for (double sign : {-1.0, 1.0}) {
      Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
      if (k < 3) {
        delta.linear() = Eigen::AngleAxisd(sign * 1e-4, Eigen::Vector3d::Unit(k)).matrix();
      } else {
        delta.translation()(k - 3) = sign * 1e-4;
      }
      EXPECT_GT(RigidCost(a, b, w, delta * fit.T), best) << "direction " << k;
    }
  }
}

// Umeyama's theorem covers rank(Sigma) = 2: coplanar points determine the rotation, and the
// det fix keeps it proper.
TEST(ClosedFormRegistrationRigid, CoplanarPointsAreNotDegenerate) {
  std::mt19937 rng(16);
  Points a = RandomPoints(rng, 40, 1.0);
  for (Eigen::Vector3d& p : a) p.z() = 0.3;
  const Eigen::Isometry3d T_true = RandomPose(rng, 30 * kDeg, 1.0);
  const RigidFit fit = FitRigidPointToPoint(a, Apply(T_true, a));
  EXPECT_FALSE(fit.degenerate);
  EXPECT_LT(AngleBetween(fit.T.linear(), T_true.linear()), 1e-9);
  EXPECT_LT(TranslationBetween(fit.T, T_true), 1e-9);
}

// b a mirror image of a: the best orthogonal map is a reflection; the fit must stay a proper
// rotation (det +1), with the residual that costs.
TEST(ClosedFormRegistrationRigid, MirroredPointsGiveAProperRotation) {
  std::mt19937 rng(17);
  const Points a = RandomPoints(rng, 100, 1.0);
  Points b = a;
  for (Eigen::Vector3d& p : b) p.x() = -p.x();
  const RigidFit fit = FitRigidPointToPoint(a, b);
  EXPECT_NEAR(fit.T.linear().determinant(), 1.0, 1e-12);
  EXPECT_NEAR((fit.T.linear().transpose() * fit.T.linear() - Eigen::Matrix3d::Identity()).norm(),
              0.0, 1e-12);
  EXPECT_GT(fit.rmse, 0.1);
}

TEST(ClosedFormRegistrationRigid, CollinearPointsAreFlaggedDegenerate) {
  std::mt19937 rng(18);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d origin(0.2, -0.4, 1.5),
      direction = Eigen::Vector3d(1, 2, -0.5).normalized();
  Points a;
  for (int i = 0; i < 30; ++i) a.push_back(origin + u(rng) * direction);
  const Eigen::Isometry3d T_true = RandomPose(rng, 30 * kDeg, 1.0);
  const Points b = Apply(T_true, a);
  const RigidFit fit = FitRigidPointToPoint(a, b);
  EXPECT_TRUE(fit.degenerate);
  // Not garbage: a proper rotation that still maps the line onto its image.
  EXPECT_TRUE(fit.T.matrix().allFinite());
  EXPECT_NEAR(fit.T.linear().determinant(), 1.0, 1e-12);
  EXPECT_LT(fit.rmse, 1e-9);
  EXPECT_LT((fit.T.linear() * direction - T_true.linear() * direction).norm(), 1e-9);

  // Collinear in b only (a is spread out): the cross-covariance has rank 1 too.
  const Points a_spread = RandomPoints(rng, 30, 1.0);
  EXPECT_TRUE(FitRigidPointToPoint(a_spread, a).degenerate);
}

TEST(ClosedFormRegistrationRigid, CoincidentPointsGiveIdentityRotation) {
  const Points a(5, Eigen::Vector3d(1, 2, 3));
  const Points b(5, Eigen::Vector3d(-1, 0, 4));
  for (bool with_scale : {false, true}) {
    const RigidFit fit = FitRigidPointToPoint(a, b, nullptr, with_scale);
    EXPECT_TRUE(fit.degenerate);
    EXPECT_EQ(fit.T.linear(), Eigen::Matrix3d::Identity());
    EXPECT_LT((fit.T * a[0] - b[0]).norm(), 1e-15);
    EXPECT_EQ(fit.scale, 1.0);
    EXPECT_EQ(fit.rmse, 0.0);
  }
}

// Far from the origin (1e5 m, as UTM-like coordinates): centring keeps the rotation exact.
TEST(ClosedFormRegistrationRigid, HugeCoordinates) {
  std::mt19937 rng(19);
  Points a = RandomPoints(rng, 200, 10.0);
  for (Eigen::Vector3d& p : a) p += Eigen::Vector3d(3e5, -2e5, 1e5);
  const Eigen::Isometry3d T_true = RandomPose(rng, 30 * kDeg, 1.0);
  const RigidFit fit = FitRigidPointToPoint(a, Apply(T_true, a));
  EXPECT_FALSE(fit.degenerate);
  EXPECT_LT(AngleBetween(fit.T.linear(), T_true.linear()), 1e-10);
  // |t| is ~1e5 here; its error is bounded by double rounding at that size.
  EXPECT_LT((fit.T.translation() - T_true.translation()).norm(), 1e-6);
  EXPECT_LT(fit.rmse, 1e-8);
}

TEST(ClosedFormRegistrationRigid, RejectsBadInput) {
  const Points a = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const Eigen::Vector3d nan(std::numeric_limits<double>::quiet_NaN(), 0, 0);
  const auto kInvalid = Error::Category::kInvalidArgument;
  ExpectError([&] { FitRigidPointToPoint(a, Points(3)); }, kInvalid, "b has 3 entries, a has 4");
  ExpectError([&] { FitRigidPointToPoint({}, {}); }, kInvalid, "0 of 0 pairs");
  std::vector<double> w = {1, 1, 1};
  ExpectError([&] { FitRigidPointToPoint(a, a, &w); }, kInvalid, "weights has 3 entries");
  w = {1, 0, 1, 0};
  ExpectError([&] { FitRigidPointToPoint(a, a, &w); }, kInvalid,
              "2 of 4 pairs have a non-zero weight, needs at least 3");
  w = {1, 1, -0.5, 1};
  ExpectError([&] { FitRigidPointToPoint(a, a, &w); }, kInvalid, "weights[2] = -0.5");
  w = {1, 1, 1, std::numeric_limits<double>::infinity()};
  ExpectError([&] { FitRigidPointToPoint(a, a, &w); }, kInvalid, "weights[3] = inf");
  w = {1, std::nan(""), 1, 1};
  ExpectError([&] { FitRigidPointToPoint(a, a, &w); }, kInvalid, "weights[1]");
  Points bad = a;
  bad[2] = nan;
  ExpectError([&] { FitRigidPointToPoint(a, bad); }, kInvalid, "b[2] = (nan");
  bad[2] = a[2];
  bad[3].z() = -std::numeric_limits<double>::infinity();
  ExpectError([&] { FitRigidPointToPoint(bad, a); }, kInvalid, "a[3] =");
  // A non-finite point is an error even with weight 0 (the contract: whatever its weight).
  w = {1, 1, 1, 0};
  ExpectError([&] { FitRigidPointToPoint(bad, a, &w); }, kInvalid, "a[3]");
}

// ---------------------------------------------------------------------------------------------
// Affine point-to-plane.

TEST(ClosedFormRegistrationAffine, RecoversRigidTransformsExactly) {
  std::mt19937 rng(21);
  for (int trial = 0; trial < 30; ++trial) {
    const Eigen::Isometry3d T_true = RandomPose(rng, 30 * kDeg, 1.0);
    const Points a = RandomPoints(rng, 12 + size_t(trial) * 10, 1.0);
    const Points b = Apply(T_true, a);
    const AffineFit fit = FitAffinePointToPlane(a, b, RandomUnitVectors(rng, a.size()));
    EXPECT_EQ(fit.rank, 12) << "trial " << trial;
    EXPECT_FALSE(fit.degenerate);
    EXPECT_TRUE(std::isfinite(fit.condition));
    EXPECT_GE(fit.condition, 1.0);
    EXPECT_LT((fit.A - T_true.linear()).norm(), 1e-9) << "trial " << trial;
    EXPECT_LT((fit.t - T_true.translation()).norm(), 1e-9) << "trial " << trial;
    EXPECT_LT(AngleBetween(fit.T_rigid.linear(), T_true.linear()), 1e-9);
    EXPECT_LT(TranslationBetween(fit.T_rigid, T_true), 1e-9);
  }
}

// A general affine map (shear, anisotropic scale) is recovered exactly, and T_rigid holds its
// polar rotation.
TEST(ClosedFormRegistrationAffine, RecoversGeneralAffineMapsAndTheirPolarRotation) {
  std::mt19937 rng(22);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int trial = 0; trial < 10; ++trial) {
    Eigen::Matrix3d A_true = RandomPose(rng, 30 * kDeg, 0).linear();
    Eigen::Matrix3d distortion = Eigen::Matrix3d::Identity();
    for (int k = 0; k < 9; ++k) distortion(k / 3, k % 3) += u(rng);
    A_true = A_true * distortion;
    const Eigen::Vector3d t_true(u(rng), u(rng), u(rng));
    const Points a = RandomPoints(rng, 300, 1.0);
    Points b;
    for (const Eigen::Vector3d& p : a) b.push_back(A_true * p + t_true);
    const AffineFit fit = FitAffinePointToPlane(a, b, RandomUnitVectors(rng, a.size()));
    EXPECT_EQ(fit.rank, 12);
    EXPECT_LT((fit.A - A_true).norm(), 1e-9) << "trial " << trial;
    EXPECT_LT((fit.t - t_true).norm(), 1e-9);
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(A_true, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d polar = svd.matrixU() * svd.matrixV().transpose();
    if (polar.determinant() < 0) {
      Eigen::Matrix3d u_fixed = svd.matrixU();
      u_fixed.col(2) *= -1;
      polar = u_fixed * svd.matrixV().transpose();
    }
    EXPECT_LT((fit.T_rigid.linear() - polar).norm(), 1e-9) << "trial " << trial;
    EXPECT_NEAR(fit.T_rigid.linear().determinant(), 1.0, 1e-12);
  }
}

// Samples on the six faces of a box, with the face normals: full rank (each pair of opposite
// faces determines one row of A and one component of t).
void SampleBox(std::mt19937& rng, int per_face, Points* points, Points* normals) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d half(0.8, 0.5, 0.3), centre(0.1, 0.2, 2.0);
  for (int axis = 0; axis < 3; ++axis) {
    for (double side : {-1.0, 1.0}) {
      for (int i = 0; i < per_face; ++i) {
        Eigen::Vector3d p(u(rng), u(rng), u(rng));
        p(axis) = side;
        points->push_back(centre + p.cwiseProduct(half));
        normals->push_back(side * Eigen::Vector3d::Unit(axis));
      }
    }
  }
}

TEST(ClosedFormRegistrationAffine, BoxFacesDetermineAllTwelveUnknowns) {
  std::mt19937 rng(23);
  Points box, box_normals;
  SampleBox(rng, 50, &box, &box_normals);
  // b = the box (the target with its normals); a = the box seen from the source frame.
  const Eigen::Isometry3d T_true = RandomPose(rng, 30 * kDeg, 1.0);
  const Points a = Apply(T_true.inverse(), box);
  const AffineFit fit = FitAffinePointToPlane(a, box, box_normals);
  EXPECT_EQ(fit.rank, 12);
  EXPECT_FALSE(fit.degenerate);
  EXPECT_LT((fit.A - T_true.linear()).norm(), 1e-9);
  EXPECT_LT(AngleBetween(fit.T_rigid.linear(), T_true.linear()), 1e-9);
  EXPECT_LT(TranslationBetween(fit.T_rigid, T_true), 1e-9);
}

TEST(ClosedFormRegistrationAffine, PlanarSceneReportsRankDeficiency) {
  std::mt19937 rng(24);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Vector3d n = Eigen::Vector3d(0.2, -0.3, 1.0).normalized();
  const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
  Points b;
  for (int i = 0; i < 200; ++i) b.push_back(Eigen::Vector3d(0, 0, 1.5) + u(rng) * e1 + u(rng) * e2);
  const Eigen::Isometry3d T_true = RandomPose(rng, 10 * kDeg, 0.2);
  const Points a = Apply(T_true.inverse(), b);
  const AffineFit fit = FitAffinePointToPlane(a, b, Points(b.size(), n));
  EXPECT_EQ(fit.rank, 3);
  EXPECT_TRUE(fit.degenerate);
  EXPECT_TRUE(std::isinf(fit.condition));
  EXPECT_TRUE(fit.A.allFinite() && fit.t.allFinite() && fit.T_rigid.matrix().allFinite());
  EXPECT_NEAR(fit.T_rigid.linear().determinant(), 1.0, 1e-12);
  // What is determined is fitted: every moved point lies on the plane again.
  for (const Eigen::Vector3d& p : a) EXPECT_NEAR(n.dot(fit.A * p + fit.t - b[0]), 0.0, 1e-9);

  // Two planes (a wedge) are still not enough.
  Points b2 = b, normals2(b.size(), n);
  const Eigen::Vector3d m = e1;
  for (int i = 0; i < 200; ++i) {
    b2.push_back(Eigen::Vector3d(0.5, 0, 1.5) + u(rng) * n + u(rng) * e2);
    normals2.push_back(m);
  }
  const AffineFit wedge = FitAffinePointToPlane(Apply(T_true.inverse(), b2), b2, normals2);
  EXPECT_LT(wedge.rank, 12);
  EXPECT_GT(wedge.rank, fit.rank);
}

TEST(ClosedFormRegistrationAffine, ZeroWeightsAreIgnoredExactly) {
  std::mt19937 rng(25);
  std::normal_distribution<double> noise(0.0, 0.003);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  const Eigen::Isometry3d T_true = RandomPose(rng, 30 * kDeg, 1.0);
  const Points a = RandomPoints(rng, 400, 1.0);
  const Points normals = RandomUnitVectors(rng, a.size());
  Points b = Apply(T_true, a);
  std::vector<double> w(a.size());
  Points a_in, b_in, n_in;
  std::vector<double> w_in;
  for (size_t i = 0; i < a.size(); ++i) {
    b[i] += noise(rng) * normals[i];
    if (i % 4 == 1) {
      b[i] += Eigen::Vector3d(3, 3, -3);
      w[i] = 0.0;
    } else {
      w[i] = u(rng);
      a_in.push_back(a[i]);
      b_in.push_back(b[i]);
      n_in.push_back(normals[i]);
      w_in.push_back(w[i]);
    }
  }
  const AffineFit all = FitAffinePointToPlane(a, b, normals, &w);
  const AffineFit in = FitAffinePointToPlane(a_in, b_in, n_in, &w_in);
  EXPECT_EQ(all.A, in.A);
  EXPECT_EQ(all.t, in.t);
  EXPECT_EQ(all.T_rigid.matrix(), in.T_rigid.matrix());
  EXPECT_EQ(all.rank, in.rank);
  EXPECT_EQ(all.condition, in.condition);
  EXPECT_LT(AngleBetween(all.T_rigid.linear(), T_true.linear()), 0.2 * kDeg);
  EXPECT_LT(TranslationBetween(all.T_rigid, T_true), 0.005);
}

// A (0, 0, 0) normal contributes no residual: adding such a pair (however far away) changes
// only the centring, not the minimiser.
TEST(ClosedFormRegistrationAffine, ZeroNormalsContributeNothing) {
  std::mt19937 rng(26);
  std::normal_distribution<double> noise(0.0, 0.003);
  const Eigen::Isometry3d T_true = RandomPose(rng, 30 * kDeg, 1.0);
  Points a = RandomPoints(rng, 300, 1.0);
  Points normals = RandomUnitVectors(rng, a.size());
  Points b = Apply(T_true, a);
  for (size_t i = 0; i < b.size(); ++i) b[i] += noise(rng) * normals[i];
  const AffineFit base = FitAffinePointToPlane(a, b, normals);
  a.push_back({40, -20, 10});
  b.push_back({-30, 5, 2});
  normals.push_back(Eigen::Vector3d::Zero());
  const AffineFit more = FitAffinePointToPlane(a, b, normals);
  EXPECT_EQ(more.rank, 12);
  EXPECT_LT((more.A - base.A).norm(), 1e-10);
  EXPECT_LT((more.t - base.t).norm(), 1e-10);
  EXPECT_LT((more.T_rigid.matrix() - base.T_rigid.matrix()).norm(), 1e-10);
}

TEST(ClosedFormRegistrationAffine, HugeCoordinates) {
  std::mt19937 rng(27);
  Points a = RandomPoints(rng, 300, 10.0);
  for (Eigen::Vector3d& p : a) p += Eigen::Vector3d(-2e5, 4e5, 50.0);
  const Eigen::Isometry3d T_true = RandomPose(rng, 30 * kDeg, 1.0);
  const AffineFit fit =
      FitAffinePointToPlane(a, Apply(T_true, a), RandomUnitVectors(rng, a.size()));
  EXPECT_EQ(fit.rank, 12);
  EXPECT_LT((fit.A - T_true.linear()).norm(), 1e-9);
  EXPECT_LT(AngleBetween(fit.T_rigid.linear(), T_true.linear()), 1e-9);
  EXPECT_LT((fit.T_rigid.translation() - T_true.translation()).norm(), 1e-5);
}

TEST(ClosedFormRegistrationAffine, RejectsBadInput) {
  std::mt19937 rng(28);
  const Points a = RandomPoints(rng, 20, 1.0);
  const Points n = RandomUnitVectors(rng, a.size());
  const auto kInvalid = Error::Category::kInvalidArgument;
  ExpectError([&] { FitAffinePointToPlane(a, a, Points(19)); }, kInvalid,
              "normals_at_b has 19 entries, a has 20");
  ExpectError([&] { FitAffinePointToPlane(a, Points(21), n); }, kInvalid, "b has 21 entries");
  Points bad_n = n;
  bad_n[7].y() = std::numeric_limits<double>::quiet_NaN();
  ExpectError([&] { FitAffinePointToPlane(a, a, bad_n); }, kInvalid, "normals_at_b[7]");
  std::vector<double> w(a.size(), 0.0);
  w[3] = 1.0;
  ExpectError([&] { FitAffinePointToPlane(a, a, n, &w); }, kInvalid,
              "1 of 20 pairs have a non-zero weight");
  w.assign(a.size(), 1.0);
  w[19] = -1.0;
  ExpectError([&] { FitAffinePointToPlane(a, a, n, &w); }, kInvalid, "weights[19] = -1");
  Points bad = a;
  bad[0].x() = std::numeric_limits<double>::infinity();
  ExpectError([&] { FitAffinePointToPlane(bad, a, n); }, kInvalid, "a[0] = (inf");
}

}  // namespace
}  // namespace vkslam::testing
