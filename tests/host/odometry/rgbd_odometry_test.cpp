// RGB-D odometry: a synthetic textured sequence of known motion (Embree renderer), CPU vs
// Vulkan trajectories, the real fr1/xyz pair against ground truth, the wide-baseline presets on
// real wide pairs, the shared TUM folders against each single term and Open3D's figures (when
// ../shared/data is present), and bad input.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "vkslam/tests/support/rgbd_sequence.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

double AngleDeg(const Eigen::Isometry3d& T) {
  return Eigen::AngleAxisd(T.rotation()).angle() * 180.0 / M_PI;
}

using Sequence = RgbdSequence;

// A textured room (3.2 x 2.6 x 2.5 m, boxes on the floor) seen by a camera that moves 1 cm and
// turns 0.6 deg per frame on average along a smooth path, 30 frames per second, QVGA.
const Sequence& SyntheticSequence() {
  static const Sequence sequence = [] {
    SyntheticScene scene;
    scene.AddRoom({0, 0, 1.25}, {1.6, 1.3, 1.25});
    scene.AddBox({0.6, 0.3, 0.25}, {0.25, 0.2, 0.25});
    scene.AddBox({-0.5, -0.4, 0.4}, {0.2, 0.3, 0.4});
    Sequence s;
    s.intrinsics = {260.f, 260.f, 159.5f, 119.5f};
    RenderOptions o;
    o.width = 320;
    o.height = 240;
    const int frames = kSanitizerBuild ? 8 : 20;  // test_support.h
    for (int i = 0; i < frames; ++i) {
      const double t = i / 30.0;
      const Eigen::Vector3d eye(-1.0 + 0.3 * t, -0.8 + 0.2 * std::sin(2.0 * t), 1.3 + 0.1 * t);
      const Eigen::Vector3d target(0.8 - 0.3 * std::sin(1.5 * t), 0.4 * t, 0.4 + 0.2 * t);
      const Eigen::Isometry3d T_world_camera = LookAt(eye, target);
      const RenderedFrame frame = Render(scene, T_world_camera, s.intrinsics, o);
      s.rgb.push_back(Grey(frame.intensity));
      s.depth.push_back(frame.depth);
      s.truth.push_back({1000.0 + t, T_world_camera});
    }
    return s;
  }();
  return sequence;
}

Trajectory RunOdometry(Context& context, const Sequence& s, const RgbdOdometryOptions& options,
                       std::vector<OdometryFrameResult>* results = nullptr) {
  RgbdOdometry odometry(context, s.intrinsics, options);
  for (size_t i = 0; i < s.rgb.size(); ++i) {
    const OdometryFrameResult r = odometry.Track(s.rgb[i], s.depth[i], s.truth[i].timestamp_s);
    if (results != nullptr) results->push_back(r);
  }
  return odometry.trajectory();
}

RgbdOdometryOptions SyntheticOptions(AlignmentTerms terms) {
  RgbdOdometryOptions o;
  o.frame.levels = 3;
  o.alignment.terms = terms;
  return o;
}

// expm(hat(xi)) of the twist ../shared/data/tum_fr1_xyz_pair's README quotes as the exercise's
// expected result (translation first).
Eigen::Isometry3d ExerciseMotion() {
  const double xi[6] = {-0.0018, 0.0065, 0.0369, -0.0287, -0.0184, -0.0004};
  Eigen::Matrix4d hat = Eigen::Matrix4d::Zero();
  hat.topLeftCorner<3, 3>() << 0, -xi[5], xi[4], xi[5], 0, -xi[3], -xi[4], xi[3], 0;
  hat.topRightCorner<3, 1>() << xi[0], xi[1], xi[2];
  // The series converges fast for a twist this small (|xi| < 0.05).
  Eigen::Matrix4d exp = Eigen::Matrix4d::Identity(), term = Eigen::Matrix4d::Identity();
  for (int k = 1; k < 12; ++k) {
    term = term * hat / double(k);
    exp += term;
  }
  Eigen::Isometry3d T;
  T.matrix() = exp;
  return T;
}

class RgbdOdometryTest : public BackendTest {};

TEST_P(RgbdOdometryTest, SyntheticSequenceHasNearZeroDrift) {
  const Sequence& s = SyntheticSequence();
  // Every mode on the CPU; on Vulkan the hybrid one (the parity test below compares the
  // photometric and hybrid trajectories of the two backends pose by pose).
  std::vector<AlignmentTerms> modes = {AlignmentTerms::kHybrid};
  if (GetParam() == Backend::kCpu) modes = {AlignmentTerms::kPhotometric, AlignmentTerms::kGeometric, AlignmentTerms::kHybrid};
  for (const AlignmentTerms terms : modes) {
    std::vector<OdometryFrameResult> results;
    const Trajectory estimate = RunOdometry(context(), s, SyntheticOptions(terms), &results);
    for (const OdometryFrameResult& r : results) EXPECT_TRUE(r.tracked) << r.solve.message;
    const RelativePoseError rpe = ComputeRpe(s.truth, estimate, 1.0, DeltaUnit::kFrames);
    std::printf(
        "[synthetic] %s on %s: RPE per frame rmse %.3f mm, %.4f deg (max %.3f mm, %.4f deg)\n",
        EnumName(terms), EnumName(GetParam()), 1e3 * rpe.translation_m.rmse, rpe.rotation_deg.rmse,
        1e3 * rpe.translation_m.max, rpe.rotation_deg.max);
    EXPECT_LT(rpe.translation_m.max, 1.0e-3) << EnumName(terms);
    EXPECT_LT(rpe.rotation_deg.max, 0.05) << EnumName(terms);
  }
}

// The pair of tests/data/tum_fr1_xyz: reference = the later frame (.275326 / .262886),
// current = the earlier one, T_current_reference = T_c2_c1 (../shared/data/tum_fr1_xyz_pair's
// README). Ground truth interpolated at the colour timestamps, as that README computes it.
// Kinect v1 colour and depth are not synchronised: each depth image is 12-15 ms older than its
// colour image, and at this speed (22 deg/s) ground truth at the depth timestamps differs from
// ground truth at the colour timestamps by 0.26 deg, a bound on what either definition can
// resolve. Measured here: photometric 0.425 deg / 1.9 mm, hybrid 0.432 deg / 1.9 mm at the
// colour timestamps (Open3D on the same pair: colour 0.38 deg / 3.7 mm, hybrid 0.44 deg /
// 3.9 mm); 0.20 / 0.21 deg at the depth timestamps.
TEST_P(RgbdOdometryTest, FrTumXyzPairMatchesGroundTruth) {
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  const RgbdFrame ref(context(), ReadRgbPng(DataPath("tum_fr1_xyz/rgb/1305031102.275326.png")),
                      ReadDepthPng(DataPath("tum_fr1_xyz/depth/1305031102.262886.png")), k);
  const RgbdFrame cur(context(), ReadRgbPng(DataPath("tum_fr1_xyz/rgb/1305031102.175304.png")),
                      ReadDepthPng(DataPath("tum_fr1_xyz/depth/1305031102.160407.png")), k);
  const Trajectory gt = ReadTumTrajectory(DataPath("tum_fr1_xyz/groundtruth.txt"));
  auto truth_between = [&](double t_ref, double t_cur) {
    Eigen::Isometry3d T_w_ref, T_w_cur;
    EXPECT_TRUE(InterpolatePose(gt, t_ref, 0.1, &T_w_ref));
    EXPECT_TRUE(InterpolatePose(gt, t_cur, 0.1, &T_w_cur));
    return Eigen::Isometry3d(T_w_cur.inverse() * T_w_ref);
  };
  const Eigen::Isometry3d truth_rgb = truth_between(1305031102.275326, 1305031102.175304);
  const Eigen::Isometry3d truth_depth = truth_between(1305031102.262886, 1305031102.160407);
  DenseRgbdAlignment alignment(context());
  const RgbdOdometryOptions defaults;
  for (const AlignmentTerms terms : {AlignmentTerms::kPhotometric, AlignmentTerms::kHybrid}) {
    RgbdAlignmentOptions o = defaults.alignment;
    o.terms = terms;
    // One pair, not a per-frame budget: the solver's own defaults (10 iterations per level).
    const DenseSolveResult r =
        AlignRgbdFrames(alignment, ref, cur, Eigen::Isometry3d::Identity(), o, DenseSolverOptions{});
    ASSERT_FALSE(r.failed) << r.message;
    const Eigen::Isometry3d error = truth_rgb.inverse() * r.T_current_reference;
    const Eigen::Isometry3d error_depth = truth_depth.inverse() * r.T_current_reference;
    std::printf(
        "[fr1/xyz pair] %s on %s: %.3f deg, %.2f mm from ground truth at the colour "
        "timestamps (%.3f deg, %.2f mm at the depth timestamps; motion %.2f deg, %.1f mm)\n",
        EnumName(terms), EnumName(GetParam()), AngleDeg(error), 1e3 * error.translation().norm(),
        AngleDeg(error_depth), 1e3 * error_depth.translation().norm(), AngleDeg(truth_rgb),
        1e3 * truth_rgb.translation().norm());
    EXPECT_LT(error.translation().norm(), 3e-3) << EnumName(terms);
    EXPECT_LT(AngleDeg(error), 0.45) << EnumName(terms);  // Open3D's figure here
    EXPECT_LT(AngleDeg(error_depth), 0.3) << EnumName(terms);
    // The motion the TUM course exercise expects for this pair from its own direct alignment,
    // xi = (-0.0018, 0.0065, 0.0369, -0.0287, -0.0184, -0.0004) (translation first, T =
    // expm(hat(xi))): we reproduce it to 0.05 deg / 1 mm; that exercise value itself lies
    // 0.4 deg from the colour-timestamp ground truth.
    const Eigen::Isometry3d error_exercise = ExerciseMotion().inverse() * r.T_current_reference;
    std::printf("[fr1/xyz pair] %s: %.3f deg, %.2f mm from the exercise's expected motion\n",
                EnumName(terms), AngleDeg(error_exercise),
                1e3 * error_exercise.translation().norm());
    EXPECT_LT(AngleDeg(error_exercise), 0.1) << EnumName(terms);
    EXPECT_LT(error_exercise.translation().norm(), 1.5e-3) << EnumName(terms);
  }
}

TEST_P(RgbdOdometryTest, RefusesBadUpdatesAndRejectsBadInput) {
  const Sequence& s = SyntheticSequence();
  const RgbdOdometryOptions options = SyntheticOptions(AlignmentTerms::kHybrid);
  {  // Identical frames: the identity, tracked.
    RgbdOdometry odometry(context(), s.intrinsics, options);
    odometry.Track(s.rgb[0], s.depth[0], 1.0);
    const OdometryFrameResult r = odometry.Track(s.rgb[0], s.depth[0], 2.0);
    EXPECT_TRUE(r.tracked) << r.solve.message;
    EXPECT_LT(r.T_world_camera.translation().norm(), 1e-4);
    EXPECT_LT(AngleDeg(r.T_world_camera), 0.01);
  }
  {  // All-invalid depth in the keyframe: nothing to warp; refused (too few inliers), the
     // predicted pose kept and the frame made the keyframe, so the next frame tracks again.
    RgbdOdometry odometry(context(), s.intrinsics, options);
    odometry.Track(s.rgb[0], DepthImageU16(s.depth[0].width, s.depth[0].height, 0), 1.0);
    const OdometryFrameResult r = odometry.Track(s.rgb[1], s.depth[1], 2.0);
    EXPECT_FALSE(r.tracked);
    EXPECT_EQ(r.solve.failure, DenseSolveFailure::kTooFewInliers) << r.solve.message;
    EXPECT_TRUE(r.T_world_camera.isApprox(Eigen::Isometry3d::Identity()));
    EXPECT_TRUE(r.new_keyframe);
    const OdometryFrameResult next = odometry.Track(s.rgb[2], s.depth[2], 3.0);
    EXPECT_TRUE(next.tracked) << next.solve.message;
    // All-invalid depth in the new frame: the photometric term needs only its intensities
    // (hybrid tracks on), the geometric term alone has nothing to associate with.
    RgbdOdometry geometric(context(), s.intrinsics, SyntheticOptions(AlignmentTerms::kGeometric));
    geometric.Track(s.rgb[0], s.depth[0], 1.0);
    const OdometryFrameResult g =
        geometric.Track(s.rgb[1], DepthImageU16(s.depth[1].width, s.depth[1].height, 0), 2.0);
    EXPECT_FALSE(g.tracked);
    EXPECT_EQ(g.solve.failure, DenseSolveFailure::kTooFewInliers) << g.solve.message;
  }
  {  // No overlap: the camera turned around (180 deg); refused, not a wild pose.
    SyntheticScene scene;
    scene.AddRoom({0, 0, 1.25}, {1.6, 1.3, 1.25});
    scene.AddBox({0.6, 0.3, 0.25}, {0.25, 0.2, 0.25});
    RenderOptions ro;
    ro.width = 320;
    ro.height = 240;
    const RenderedFrame a = Render(scene, LookAt({0, 0, 1.2}, {1, 0.2, 0.8}), s.intrinsics, ro);
    const RenderedFrame b = Render(scene, LookAt({0, 0, 1.2}, {-1, -0.2, 0.8}), s.intrinsics, ro);
    RgbdOdometry odometry(context(), s.intrinsics, options);
    odometry.Track(Grey(a.intensity), a.depth, 1.0);
    const OdometryFrameResult r = odometry.Track(Grey(b.intensity), b.depth, 2.0);
    EXPECT_FALSE(r.tracked) << "moved " << r.T_world_camera.translation().norm() << " m, "
                            << AngleDeg(r.T_world_camera) << " deg, inlier ratio "
                            << r.solve.inlier_ratio << " inliers " << r.solve.inliers << " cost "
                            << r.solve.final_cost << " iterations " << r.solve.iterations << " sigma "
                            << r.photometric_sigma << " geometric ratio " << r.geometric_inlier_ratio;
    EXPECT_EQ(r.solve.failure, DenseSolveFailure::kTooFewInliers) << r.solve.message;
    EXPECT_TRUE(r.T_world_camera.isApprox(Eigen::Isometry3d::Identity()));
  }
  RgbdOdometry odometry(context(), s.intrinsics, options);
  odometry.Track(s.rgb[0], s.depth[0], 1.0);
  ExpectError([&] { odometry.Track(s.rgb[1], s.depth[1], 1.0); },
              Error::Category::kInvalidArgument, "does not follow");
  ExpectError([&] { odometry.Track(RgbImage(64, 48), DepthImageU16(64, 48), 3.0); },
              Error::Category::kInvalidArgument, "after frames of 320x240");
  ExpectError([&] { odometry.Track(s.rgb[1], DepthImageU16(64, 48), 3.0); },
              Error::Category::kInvalidArgument, "differ in size");
  RgbdOdometryOptions bad = options;
  bad.keyframe_min_inlier_ratio = 2.0;
  ExpectError([&] { RgbdOdometry(context(), s.intrinsics, bad); },
              Error::Category::kInvalidArgument,
              "RgbdOdometryOptions::keyframe_min_inlier_ratio = 2 must be in [0, 1]");
}

VKSLAM_INSTANTIATE_BACKENDS(RgbdOdometryTest);

// The wide-baseline presets: a pyramid down to a coarsest shorter side of 15 pixels or more (at
// most six levels) that keeps the caller's other frame fields, and a solver without the
// odometry's update limit; RgbdFrame accepts what the preset gives.
TEST(WideBaselineDefaultsTest, PyramidReachesFifteenPixelsAndSolverHasNoUpdateLimit) {
  RgbdFrameOptions base;
  base.depth_scale = 1000.f;
  base.max_depth_m = 5.f;
  struct Case {
    int width, height, levels;
  };
  for (const Case c : {Case{640, 480, 6}, Case{320, 240, 5}, Case{1280, 720, 6}, Case{64, 48, 2},
                       Case{20, 20, 1}}) {
    const RgbdFrameOptions o = WideBaselineFrameDefaults(c.width, c.height, base);
    EXPECT_EQ(o.levels, c.levels) << c.width << "x" << c.height;
    EXPECT_EQ(o.depth_scale, 1000.f);
    EXPECT_EQ(o.max_depth_m, 5.f);
  }
  const DenseSolverOptions s = WideBaselineSolverDefaults();
  EXPECT_EQ(s.Validate(), "");
  EXPECT_TRUE(std::isinf(s.max_translation_m));
  EXPECT_TRUE(std::isinf(s.max_rotation_deg));
  EXPECT_EQ(s.max_iterations, std::vector<int>{10});

  // A VGA frame with the preset's six levels builds, and its coarsest level is 20 x 15.
  Context& context = SharedContext(Backend::kCpu);
  const RgbdFrame frame(context, ReadRgbPng(DataPath("tum_fr1_xyz/rgb/1305031102.275326.png")),
                        ReadDepthPng(DataPath("tum_fr1_xyz/depth/1305031102.262886.png")),
                        TumFreiburg1Intrinsics(), WideBaselineFrameDefaults(640, 480));
  EXPECT_EQ(frame.levels(), 6);
}

// The wide-baseline presets on real pairs, from identity, against ground truth at the colour
// timestamps. The fr1/xyz pair (bundled, 5 cm / 2.4 deg apart) stays within the bars of
// FrTumXyzPairMatchesGroundTruth; two pairs of ../shared/data/tum_fr1_rpy_mid_15hz that the
// odometry's defaults miss by 8-15 deg (wide-baseline bench: 0.27 s apart, 2.8 cm / 15.6 deg;
// 3 s apart, 6.2 cm / 10.4 deg) are recovered within the bench's 2 cm / 1 deg.
TEST_P(RgbdOdometryTest, WideBaselinePresetsRecoverWidePairs) {
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  const RgbdFrameOptions frame_options = WideBaselineFrameDefaults(640, 480);
  const DenseSolverOptions solver = WideBaselineSolverDefaults();
  DenseRgbdAlignment alignment(context());
  const RgbdAlignmentOptions hybrid;  // the default terms
  auto error_of = [&](const RgbdFrame& reference, const RgbdFrame& current,
                      const Eigen::Isometry3d& truth) {
    const DenseSolveResult r = AlignRgbdFrames(alignment, reference, current,
                                               Eigen::Isometry3d::Identity(), hybrid, solver);
    EXPECT_FALSE(r.failed) << r.message;
    return Eigen::Isometry3d(truth.inverse() * r.T_current_reference);
  };
  {
    const RgbdFrame ref(context(), ReadRgbPng(DataPath("tum_fr1_xyz/rgb/1305031102.275326.png")),
                        ReadDepthPng(DataPath("tum_fr1_xyz/depth/1305031102.262886.png")), k,
                        frame_options);
    const RgbdFrame cur(context(), ReadRgbPng(DataPath("tum_fr1_xyz/rgb/1305031102.175304.png")),
                        ReadDepthPng(DataPath("tum_fr1_xyz/depth/1305031102.160407.png")), k,
                        frame_options);
    const Trajectory gt = ReadTumTrajectory(DataPath("tum_fr1_xyz/groundtruth.txt"));
    Eigen::Isometry3d T_w_ref, T_w_cur;
    ASSERT_TRUE(InterpolatePose(gt, 1305031102.275326, 0.1, &T_w_ref));
    ASSERT_TRUE(InterpolatePose(gt, 1305031102.175304, 0.1, &T_w_cur));
    const Eigen::Isometry3d error = error_of(ref, cur, T_w_cur.inverse() * T_w_ref);
    std::printf("[wide preset] fr1/xyz pair on %s: %.3f deg, %.2f mm\n", EnumName(GetParam()),
                AngleDeg(error), 1e3 * error.translation().norm());
    EXPECT_LT(error.translation().norm(), 3e-3);
    EXPECT_LT(AngleDeg(error), 0.45);
  }
  const std::string folder = SharedDataFolder("tum_fr1_rpy_mid_15hz");
  if (!std::ifstream(folder + "/associations.txt").good()) {
    GTEST_SKIP() << folder << " is not here (set VKSLAM_SHARED_DATA to the shared data folder)";
  }
  const std::vector<TumFrame> frames = ReadTumRgbdFolder(folder, folder + "/associations.txt");
  const Trajectory gt = ReadTumTrajectory(folder + "/groundtruth.txt");
  auto frame_at = [&](double t, Eigen::Isometry3d* T_world) {
    for (const TumFrame& f : frames) {
      if (std::abs(f.rgb_timestamp_s - t) > 1e-4) continue;
      EXPECT_TRUE(InterpolatePose(gt, f.rgb_timestamp_s, 0.02, T_world));
      return RgbdFrame(context(), ReadRgbPng(f.rgb_path), ReadDepthPng(f.depth_path), k,
                       frame_options);
    }
    throw std::runtime_error("no frame at " + std::to_string(t) + " in " + folder);
  };
  for (const auto& [t_ref, t_cur] : {std::pair{1305031242.861682, 1305031243.129686},
                                     std::pair{1305031235.393686, 1305031238.393667}}) {
    Eigen::Isometry3d T_w_ref, T_w_cur;
    const RgbdFrame ref = frame_at(t_ref, &T_w_ref);
    const RgbdFrame cur = frame_at(t_cur, &T_w_cur);
    const Eigen::Isometry3d truth = T_w_cur.inverse() * T_w_ref;
    const Eigen::Isometry3d error = error_of(ref, cur, truth);
    std::printf(
        "[wide preset] 15 Hz pair %.6f -> %.6f (%.1f cm, %.1f deg apart) on %s: %.3f deg, "
        "%.2f mm\n",
        t_ref, t_cur, 100 * truth.translation().norm(), AngleDeg(truth), EnumName(GetParam()),
        AngleDeg(error), 1e3 * error.translation().norm());
    EXPECT_LT(error.translation().norm(), 0.02) << t_ref;
    EXPECT_LT(AngleDeg(error), 1.0) << t_ref;
  }
}

class RgbdOdometryParityTest : public ParityTest {};

// Whole trajectories over 20 frames (8 under the sanitizers): every pose within 1 mm and 0.05 deg
// between the backends.
TEST_F(RgbdOdometryParityTest, SyntheticTrajectories) {
  const Sequence& s = SyntheticSequence();
  for (const AlignmentTerms terms : {AlignmentTerms::kPhotometric, AlignmentTerms::kHybrid}) {
    const Trajectory a = RunOdometry(cpu(), s, SyntheticOptions(terms));
    const Trajectory b = RunOdometry(gpu(), s, SyntheticOptions(terms));
    ASSERT_EQ(a.size(), b.size());
    double worst_m = 0.0, worst_deg = 0.0;
    for (size_t i = 0; i < a.size(); ++i) {
      const Eigen::Isometry3d d = a[i].T_world_camera.inverse() * b[i].T_world_camera;
      worst_m = std::max(worst_m, d.translation().norm());
      worst_deg = std::max(worst_deg, AngleDeg(d));
    }
    std::printf(
        "[parity] %s: CPU vs Vulkan poses differ by at most %.4f mm, %.5f deg over %zu frames\n",
        EnumName(terms), 1e3 * worst_m, worst_deg, a.size());
    EXPECT_LT(worst_m, 1e-3) << EnumName(terms);
    EXPECT_LT(worst_deg, 0.05) << EnumName(terms);
  }
}

// Whole shared TUM folders, CPU backend (the Vulkan backend gives the same trajectories: bench
// README): the default mode (hybrid) is no worse than the better single term on ATE and both
// RPEs, and better than Open3D 0.16's colour odometry on the same frames (bench, peers on:
// ATE m / RPE m/s / RPE deg/s). Segment A is where the weights were tuned; the 15 Hz part
// (revisits, dropped frames) was not tuned on. Ground truth interpolated at the colour
// timestamps.
struct OdometryMetrics {
  double ate_m = 0, rpe_m_per_s = 0, rpe_deg_per_s = 0;
  int refused = 0;
};

OdometryMetrics TrackFolder(const std::string& folder, AlignmentTerms terms) {
  const std::vector<TumFrame> frames = ReadTumRgbdFolder(folder, folder + "/associations.txt");
  RgbdOdometryOptions options;
  options.alignment.terms = terms;
  RgbdOdometry odometry(SharedContext(Backend::kCpu), TumFreiburg1Intrinsics(), options);
  OdometryMetrics m;
  for (const TumFrame& f : frames) {
    m.refused +=
        odometry.Track(ReadRgbPng(f.rgb_path), ReadDepthPng(f.depth_path), f.rgb_timestamp_s)
                .tracked
            ? 0
            : 1;
  }
  const Trajectory gt = ReadTumTrajectory(folder + "/groundtruth.txt");
  TrajectoryEvaluationOptions eval;
  eval.match = GroundTruthMatch::kInterpolated;
  m.ate_m = ComputeAte(gt, odometry.trajectory(), eval).translation_m.rmse;
  const RelativePoseError rpe = ComputeRpe(gt, odometry.trajectory(), 1.0, DeltaUnit::kSeconds, eval);
  m.rpe_m_per_s = rpe.translation_m.rmse;
  m.rpe_deg_per_s = rpe.rotation_deg.rmse;
  std::printf("[%s] %-11s %zu frames, %d refused: ATE %.4f m, RPE %.4f m/s %.3f deg/s\n",
              folder.substr(folder.rfind('/') + 1).c_str(), EnumName(terms), frames.size(),
              m.refused, m.ate_m, m.rpe_m_per_s, m.rpe_deg_per_s);
  return m;
}

struct SharedFolderCase {
  const char* folder;
  OdometryMetrics open3d_color;  // the bench's Open3D colour row on the same frames
};

class RgbdOdometryRealTest : public ::testing::TestWithParam<SharedFolderCase> {};

TEST_P(RgbdOdometryRealTest, DefaultModeBeatsEachTermAndOpen3d) {
  // An accuracy test: under the sanitizers these frames take minutes on 2 cores, and the
  // synthetic and fr1/xyz tests above run the same code there.
  if (kSanitizerBuild) GTEST_SKIP() << "accuracy on real sequences: release build only";
  const std::string folder = SharedDataFolder(GetParam().folder);
  if (!std::ifstream(folder + "/associations.txt").good()) {
    GTEST_SKIP() << folder << " is not here (set VKSLAM_SHARED_DATA to the shared data folder)";
  }
  const OdometryMetrics hybrid = TrackFolder(folder, AlignmentTerms::kHybrid);
  const OdometryMetrics photometric = TrackFolder(folder, AlignmentTerms::kPhotometric);
  const OdometryMetrics geometric = TrackFolder(folder, AlignmentTerms::kGeometric);
  EXPECT_EQ(hybrid.refused, 0);
  const OdometryMetrics& o3d = GetParam().open3d_color;
  EXPECT_LT(hybrid.ate_m, o3d.ate_m);
  EXPECT_LT(hybrid.rpe_m_per_s, o3d.rpe_m_per_s);
  EXPECT_LT(hybrid.rpe_deg_per_s, o3d.rpe_deg_per_s);
  for (const OdometryMetrics* single : {&photometric, &geometric}) {
    EXPECT_LE(hybrid.ate_m, single->ate_m);
    EXPECT_LE(hybrid.rpe_m_per_s, single->rpe_m_per_s);
    EXPECT_LE(hybrid.rpe_deg_per_s, single->rpe_deg_per_s);
  }
}

INSTANTIATE_TEST_SUITE_P(
    SharedTumFolders, RgbdOdometryRealTest,
    ::testing::Values(SharedFolderCase{"tum_fr1_rpy_seg_a", {0.0346, 0.0763, 2.79}},
                      SharedFolderCase{"tum_fr1_rpy_mid_15hz", {6.20, 4.03, 21.9}}),
    [](const ::testing::TestParamInfo<SharedFolderCase>& info) {
      return std::string(info.param.folder);
    });

}  // namespace
}  // namespace vkslam::testing
