// DenseRgbdAlignment: the normal equations' gradient against finite differences of the cost,
// CPU vs Vulkan parity of the packed normal equations on the bundled TUM pair, and bad input.
#include <cmath>

#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

struct TumPair {
  RgbImage rgb_ref, rgb_cur;
  DepthImageU16 depth_ref, depth_cur;
};

const TumPair& BundledPair() {
  static const TumPair pair = [] {
    TumPair p;
    p.rgb_ref = ReadRgbPng(DataPath("tum_fr1_xyz/rgb/1305031102.275326.png"));
    p.depth_ref = ReadDepthPng(DataPath("tum_fr1_xyz/depth/1305031102.262886.png"));
    p.rgb_cur = ReadRgbPng(DataPath("tum_fr1_xyz/rgb/1305031102.175304.png"));
    p.depth_cur = ReadDepthPng(DataPath("tum_fr1_xyz/depth/1305031102.160407.png"));
    return p;
  }();
  return pair;
}

// exp(delta) for a small twist, translation first (a first-order pose is enough for tests
// that only need "near the solution").
Eigen::Isometry3d Twist(double vx, double vy, double vz, double wx, double wy, double wz) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w(wx, wy, wz);
  if (w.norm() > 0) T.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(vx, vy, vz);
  return T;
}

// A pose near the pair's ground truth (tests/data/README.md: xi_GT).
Eigen::Isometry3d NearTruth() { return Twist(-0.002, 0.005, 0.03, -0.03, -0.012, 0.001); }

RgbdAlignmentOptions OptionsFor(AlignmentTerms terms, RobustLoss loss) {
  RgbdAlignmentOptions o;
  o.terms = terms;
  o.photometric.loss = loss;
  o.geometric.loss = loss == RobustLoss::kStudentT ? RobustLoss::kHuber : loss;
  return o;
}

double RelativeDifference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / std::max(1e-300, a.norm());
}

class RgbdAlignmentTest : public BackendTest {};

// A textured plane seen from two poses, rendered analytically: the plane n . X = d of the
// reference camera frame carries a smooth intensity (periods of 0.25 m and more, 20+ pixels), so
// central-difference gradients are close to the true derivatives.
struct PlaneView {
  RgbImage rgb;
  DepthImageU16 depth;
};
PlaneView RenderTexturedPlane(const PinholeIntrinsics& k, int w, int h,
                              const Eigen::Isometry3d& T_camera_reference) {
  const Eigen::Vector3d n = Eigen::Vector3d(0.25, -0.2, -1.0).normalized();
  const double d = -1.5;  // n . X = d: about 1.5 m in front of the reference camera
  const Eigen::Isometry3d T_reference_camera = T_camera_reference.inverse();
  PlaneView view{RgbImage(w, h), DepthImageU16(w, h)};
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const Eigen::Vector3d ray((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
      const Eigen::Vector3d origin = T_reference_camera.translation();
      const Eigen::Vector3d dir = T_reference_camera.linear() * ray;
      const double s = (d - n.dot(origin)) / n.dot(dir);  // camera z of the hit = s
      const Eigen::Vector3d X = origin + s * dir;
      const double albedo = 0.5 + 0.2 * std::sin(2 * M_PI * X.x() / 0.25) +
                            0.15 * std::sin(2 * M_PI * (X.y() + 0.3 * X.x()) / 0.31);
      const uint8_t grey = uint8_t(std::lround(255.0 * albedo));
      view.rgb.at(u, v) = {grey, grey, grey};
      view.depth.at(u, v) = uint16_t(std::lround(s * 5000.0));
    }
  }
  return view;
}

// With L2 weights the cost is sum r^2 / sigma^2 and its derivative along delta_k is 2 g_k:
// central differences of the cost at exp(+-eps e_k) T check every Jacobian column the kernels
// build (and their sign and perturbation convention).
TEST_P(RgbdAlignmentTest, GradientMatchesFiniteDifferencesOfTheCost) {
  const PinholeIntrinsics k{260.f, 260.f, 159.5f, 119.5f};
  const Eigen::Isometry3d T_true = Twist(0.03, -0.02, 0.04, 0.02, -0.03, 0.01);
  const PlaneView a = RenderTexturedPlane(k, 320, 240, Eigen::Isometry3d::Identity());
  const PlaneView b = RenderTexturedPlane(k, 320, 240, T_true);
  RgbdFrameOptions fo;
  fo.levels = 2;
  const RgbdFrame ref(context(), a.rgb, a.depth, k, fo);
  const RgbdFrame cur(context(), b.rgb, b.depth, k, fo);
  DenseRgbdAlignment alignment(context());
  const Eigen::Isometry3d T = Twist(0.005, 0.004, -0.006, -0.004, 0.003, 0.005) * T_true;
  for (const AlignmentTerms terms : {AlignmentTerms::kPhotometric, AlignmentTerms::kGeometric}) {
    RgbdAlignmentOptions o = OptionsFor(terms, RobustLoss::kL2);
    o.max_distance_m = 1.0f;  // no pixel enters or leaves by distance while the pose moves
    const int level = 0;
    const NormalEquations at = alignment.Evaluate(ref, cur, level, T, o).combined;
    ASSERT_GT(at.count, 50000);
    for (int axis = 0; axis < 6; ++axis) {
      const double eps = 1e-5;
      Vector6d d = Vector6d::Zero();
      d(axis) = eps;
      auto cost_at = [&](const Vector6d& delta) {
        const Eigen::Isometry3d step =
            Twist(delta(0), delta(1), delta(2), delta(3), delta(4), delta(5));
        return alignment.Evaluate(ref, cur, level, step * T, o).combined.cost;
      };
      const double numeric = (cost_at(d) - cost_at(-d)) / (2 * eps);
      EXPECT_NEAR(numeric, 2 * at.g(axis), 0.02 * 2 * at.g.norm())
          << EnumName(terms) << " axis " << axis;
    }
  }
}

TEST_P(RgbdAlignmentTest, IdenticalFramesHaveZeroResidualsAtIdentity) {
  const TumPair& p = BundledPair();
  const RgbdFrame a(context(), p.rgb_ref, p.depth_ref, TumFreiburg1Intrinsics());
  const RgbdFrame b(context(), p.rgb_ref, p.depth_ref, TumFreiburg1Intrinsics());
  DenseRgbdAlignment alignment(context());
  const RgbdTermEquations e = alignment.Evaluate(
      a, b, 0, Eigen::Isometry3d::Identity(), OptionsFor(AlignmentTerms::kHybrid, RobustLoss::kStudentT));
  // Every valid pixel off the last row and column finds itself (up to float rounding).
  EXPECT_GT(e.photometric.count, 0.97 * double(e.photometric.candidates));
  EXPECT_GT(e.geometric.count, 0.97 * double(e.geometric.candidates));
  EXPECT_LT(e.geometric.cost, 1e-6 * double(e.geometric.count));
  // The Student-t scale collapses to its floor; residuals stay at float rounding.
  EXPECT_NEAR(e.photometric_sigma, 1e-3, 1e-6);
  EXPECT_LT(e.photometric.cost, 1e-3 * double(e.photometric.count));
}

TEST_P(RgbdAlignmentTest, RejectsBadInput) {
  const TumPair& p = BundledPair();
  const RgbdFrame a(context(), p.rgb_ref, p.depth_ref, TumFreiburg1Intrinsics());
  DenseRgbdAlignment alignment(context());
  RgbdAlignmentOptions o;
  o.photometric.sigma = 0.f;
  ExpectError([&] { alignment.Evaluate(a, a, 0, Eigen::Isometry3d::Identity(), o); },
              Error::Category::kInvalidArgument, "photometric.sigma");
  o = {};
  o.max_normal_angle_deg = 0.f;
  ExpectError([&] { alignment.Evaluate(a, a, 0, Eigen::Isometry3d::Identity(), o); },
              Error::Category::kInvalidArgument, "max_normal_angle_deg");
  ExpectError([&] { alignment.Evaluate(a, a, 4, Eigen::Isometry3d::Identity(), {}); },
              Error::Category::kInvalidArgument, "level 4");
  Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
  scaled.linear() *= 2.0;
  ExpectError([&] { alignment.Evaluate(a, a, 0, scaled, {}); }, Error::Category::kInvalidArgument,
              "not a rigid transform");
  Eigen::Isometry3d nan = Eigen::Isometry3d::Identity();
  nan.translation().x() = std::nan("");
  ExpectError([&] { alignment.Evaluate(a, a, 0, nan, {}); }, Error::Category::kInvalidArgument,
              "not finite");
  const Backend other = GetParam() == Backend::kCpu ? Backend::kVulkan : Backend::kCpu;
  if (SkipReason(other).empty()) {
    const RgbdFrame b(SharedContext(other), p.rgb_ref, p.depth_ref, TumFreiburg1Intrinsics());
    ExpectError([&] { alignment.Evaluate(a, b, 0, Eigen::Isometry3d::Identity(), {}); },
                Error::Category::kInvalidArgument, "another context");
  }
  ExpectError([] { ParseEnum<RobustLoss>("bisquare"); }, Error::Category::kInvalidArgument,
              "unknown robust loss 'bisquare' (expected l2, huber, cauchy, tukey or student-t)");
  EXPECT_EQ(ParseEnum<RobustLoss>("Student-T"), RobustLoss::kStudentT);
  // One loss enum for every term: the RGB-D terms refuse the ICP-only ones, naming the field.
  RgbdAlignmentOptions cauchy;
  cauchy.photometric.loss = RobustLoss::kCauchy;
  EXPECT_EQ(cauchy.Validate(),
            "RgbdAlignmentOptions::photometric.loss = cauchy is not one the RGB-D terms implement "
            "(l2, huber or student-t)");
  ExpectError([&] { alignment.Evaluate(a, a, 0, Eigen::Isometry3d::Identity(), cauchy); },
              Error::Category::kInvalidArgument, "photometric.loss = cauchy");
  EXPECT_EQ(RgbdAlignmentOptions().Validate(), "");
  ExpectError([] { ParseEnum<AlignmentTerms>("icp"); }, Error::Category::kInvalidArgument, "icp");
}

VKSLAM_INSTANTIATE_BACKENDS(RgbdAlignmentTest);

class RgbdAlignmentParityTest : public ParityTest {};

TEST_F(RgbdAlignmentParityTest, PackedNormalEquationsOnTheTumPair) {
  const TumPair& p = BundledPair();
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  const RgbdFrame ref_cpu(cpu(), p.rgb_ref, p.depth_ref, k), cur_cpu(cpu(), p.rgb_cur, p.depth_cur, k);
  const RgbdFrame ref_gpu(gpu(), p.rgb_ref, p.depth_ref, k), cur_gpu(gpu(), p.rgb_cur, p.depth_cur, k);
  DenseRgbdAlignment on_cpu(cpu()), on_gpu(gpu());
  struct Case {
    AlignmentTerms terms;
    RobustLoss loss;
  };
  for (const Case c : {Case{AlignmentTerms::kPhotometric, RobustLoss::kStudentT},
                       Case{AlignmentTerms::kPhotometric, RobustLoss::kHuber},
                       Case{AlignmentTerms::kGeometric, RobustLoss::kHuber},
                       Case{AlignmentTerms::kGeometric, RobustLoss::kL2},
                       Case{AlignmentTerms::kHybrid, RobustLoss::kStudentT}}) {
    const RgbdAlignmentOptions o = OptionsFor(c.terms, c.loss);
    for (const Eigen::Isometry3d& T : {Eigen::Isometry3d(Eigen::Isometry3d::Identity()), NearTruth()}) {
      for (int level = 0; level < ref_cpu.levels(); ++level) {
        const RgbdTermEquations a = on_cpu.Evaluate(ref_cpu, cur_cpu, level, T, o);
        const RgbdTermEquations b = on_gpu.Evaluate(ref_gpu, cur_gpu, level, T, o);
        const std::string what = std::string(EnumName(c.terms)) + "/" + EnumName(c.loss) +
                                 " level " + std::to_string(level);
        EXPECT_LE(RelativeDifference(a.combined.H, b.combined.H), kAlignmentParityRelative) << what;
        EXPECT_LE(RelativeDifference(a.combined.g, b.combined.g), kAlignmentParityRelative) << what;
        EXPECT_NEAR(a.combined.cost, b.combined.cost, kAlignmentParityRelative * a.combined.cost) << what;
        EXPECT_NEAR(a.photometric_sigma, b.photometric_sigma, 1e-5 * a.photometric_sigma) << what;
        // Counts: the same except where float rounding moves a warped point across a border.
        EXPECT_NEAR(double(a.combined.count), double(b.combined.count), 2 + 1e-4 * a.combined.count) << what;
        EXPECT_EQ(a.combined.candidates, b.combined.candidates) << what;
      }
    }
  }
}

}  // namespace
}  // namespace vkslam::testing
