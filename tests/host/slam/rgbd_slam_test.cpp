// RgbdSlam (host/slam/rgbd_slam.h): a synthetic room circuit whose camera returns to its start
// (loop found, drift corrected), the worker thread against the caller's thread (same result),
// real TUM folders against the ground truth (when ../shared/data is present), and bad input.
#include "vkslam/host/slam/rgbd_slam.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "vkslam/host/evaluation/trajectory_evaluation.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/io/tum_dataset.h"
#include "vkslam/host/synthetic/synthetic_scene.h"
#include "vkslam/tests/support/rgbd_sequence.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam {
namespace {

using namespace vkslam::testing;

using Sequence = RgbdSequence;

// A textured room (4 x 3.4 x 2.5 m, boxes on the floor) and a camera that walks a circle of
// 0.4 m radius at 1.2 m height, looking outwards and a little down, once and a half around, at
// 15 frames per second, 160 x 120 pixels, Kinect depth noise and intensity noise: after 5 s the
// camera sees again what it saw at the start, and the odometry of so few, noisy pixels has
// drifted by over a centimetre by then (ATE 1.6 cm over the 7.5 s).
const Sequence& RoomCircuit() {
  static const Sequence sequence = [] {
    SyntheticScene scene;
    scene.AddRoom({0, 0, 1.25}, {2.0, 1.7, 1.25});
    scene.AddBox({1.2, 0.5, 0.3}, {0.3, 0.25, 0.3});
    scene.AddBox({-1.1, -0.6, 0.45}, {0.25, 0.35, 0.45});
    scene.AddBox({0.2, -1.2, 0.2}, {0.4, 0.2, 0.2});
    Sequence s;
    s.intrinsics = {130.f, 130.f, 79.5f, 59.5f};
    RenderOptions o;
    o.width = 160;
    o.height = 120;
    o.depth_noise = DepthNoise::kKinect;
    o.intensity_noise_sigma = 0.02;
    const int frames_per_turn = 75;  // 5 s: 4.8 deg and 3.4 cm per frame
    for (int i = 0; i <= frames_per_turn * 3 / 2; ++i) {
      const double a = 2.0 * M_PI * i / frames_per_turn;
      const Eigen::Vector3d eye(0.4 * std::cos(a), 0.4 * std::sin(a), 1.2);
      const Eigen::Vector3d target = eye + Eigen::Vector3d(std::cos(a), std::sin(a), -0.35);
      const Eigen::Isometry3d T_world_camera = LookAt(eye, target);
      o.seed = 1000u + uint32_t(i);
      const RenderedFrame frame = Render(scene, T_world_camera, s.intrinsics, o);
      s.rgb.push_back(Grey(frame.intensity));
      s.depth.push_back(frame.depth);
      s.truth.push_back({2000.0 + i / 15.0, T_world_camera});
    }
    return s;
  }();
  return sequence;
}

RgbdSlamOptions SyntheticOptions(bool background) {
  RgbdSlamOptions o;
  o.odometry.frame.levels = 3;
  o.background = background;
  return o;
}

double Ate(const Trajectory& truth, const Trajectory& estimate) {
  return ComputeAte(truth, estimate).translation_m.rmse;
}

class RgbdSlamTest : public BackendTest {};

TEST_P(RgbdSlamTest, RoomCircuitClosesItsLoop) {
  const Sequence& s = RoomCircuit();
  // The worker's own context: on Vulkan a second device, with the validation layer on.
  RgbdSlamOptions options = SyntheticOptions(true);
  options.loop_context.enable_validation = GetParam() == Backend::kVulkan;
  RgbdSlam slam(context(), s.intrinsics, options);
  for (size_t i = 0; i < s.rgb.size(); ++i)
    slam.Track(s.rgb[i], s.depth[i], s.truth[i].timestamp_s);
  slam.Finish();
  const SlamStats stats = slam.stats();
  const double odometry_ate = Ate(s.truth, slam.odometry_trajectory());
  const double slam_ate = Ate(s.truth, slam.trajectory());
  std::printf("[%s] %d keyframes, %d loops tried, %d accepted; ATE odometry %.4f m, SLAM %.4f m\n",
              EnumName(GetParam()), stats.keyframes, stats.candidates, stats.accepted, odometry_ate,
              slam_ate);
  EXPECT_GE(stats.accepted, 1);
  EXPECT_GT(odometry_ate, 0.01);  // the test needs drift to correct
  EXPECT_LE(slam_ate, odometry_ate / 3.0);
  // Every accepted loop joins frames at least 3 s apart and measures their true relative pose.
  for (const SlamLoop& l : slam.loops()) {
    if (!l.verification.accepted) continue;
    EXPECT_GE(l.query_timestamp_s - l.candidate_timestamp_s, 3.0);
    const auto at = [&](double t) {
      for (const StampedPose& p : s.truth) {
        if (std::abs(p.timestamp_s - t) < 1e-9) return p.T_world_camera;
      }
      ADD_FAILURE() << "no true pose at " << t;
      return Eigen::Isometry3d::Identity();
    };
    const PoseError e = Compare(at(l.candidate_timestamp_s).inverse() * at(l.query_timestamp_s),
                                l.verification.T_candidate_query);
    EXPECT_LT(e.translation_m, 0.01) << l.candidate_id << " -> " << l.query_id;
    EXPECT_LT(e.rotation_deg, 0.5) << l.candidate_id << " -> " << l.query_id;
  }
  // The graph: one node per keyframe, one odometry edge between consecutive ones, the loops.
  const PoseGraph graph = slam.graph();
  EXPECT_EQ(int(graph.nodes().size()), stats.keyframes);
  EXPECT_EQ(int(graph.edges().size()), stats.keyframes - 1 + stats.accepted);
  EXPECT_EQ(graph.Problem(), "");
  ASSERT_NE(slam.loop_context(), nullptr);
  EXPECT_EQ(slam.loop_context()->backend(), GetParam());
  for (const std::string& m : slam.loop_context()->validation_messages()) ADD_FAILURE() << m;
}

TEST_P(RgbdSlamTest, WithoutLoopClosureItIsTheOdometry) {
  const Sequence& s = RoomCircuit();
  RgbdSlamOptions o = SyntheticOptions(false);
  o.loop_closure = false;
  RgbdSlam slam(context(), s.intrinsics, o);
  const size_t frames = kSanitizerBuild ? 6 : s.rgb.size();
  for (size_t i = 0; i < frames; ++i) slam.Track(s.rgb[i], s.depth[i], s.truth[i].timestamp_s);
  slam.Finish();
  const Trajectory a = slam.trajectory(), b = slam.odometry_trajectory();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].timestamp_s, b[i].timestamp_s);
    EXPECT_LT(Compare(a[i].T_world_camera, b[i].T_world_camera).translation_m, 1e-9) << i;
  }
  EXPECT_EQ(slam.stats().candidates, 0);
}

VKSLAM_INSTANTIATE_BACKENDS(RgbdSlamTest);

// The worker decides each keyframe from the keyframes before it alone: the result after Finish()
// is the same, bit for bit, with and without the worker thread, however the threads interleave.
TEST(RgbdSlamThreadsTest, WorkerThreadGivesTheSameResultAsTheCallersThread) {
  const Sequence& s = RoomCircuit();
  Trajectory results[2];
  int accepted[2] = {0, 0};
  for (int background = 0; background < 2; ++background) {
    RgbdSlam slam(SharedContext(Backend::kCpu), s.intrinsics, SyntheticOptions(background == 1));
    for (size_t i = 0; i < s.rgb.size(); ++i)
      slam.Track(s.rgb[i], s.depth[i], s.truth[i].timestamp_s);
    slam.Finish();
    results[background] = slam.trajectory();
    accepted[background] = slam.stats().accepted;
  }
  EXPECT_EQ(accepted[0], accepted[1]);
  ASSERT_EQ(results[0].size(), results[1].size());
  for (size_t i = 0; i < results[0].size(); ++i) {
    EXPECT_TRUE(results[0][i].T_world_camera.matrix() == results[1][i].T_world_camera.matrix())
        << "frame " << i;
  }
}

TEST(RgbdSlamInputTest, BadOptionsAndFramesAreNamedErrors) {
  Context& context = SharedContext(Backend::kCpu);
  const PinholeIntrinsics k{260.f, 260.f, 159.5f, 119.5f};
  RgbdSlamOptions o;
  o.loop.min_time_gap_s = -1.0;
  ExpectError([&] { RgbdSlam slam(context, k, o); }, Error::Category::kInvalidArgument,
              "loop.min_time_gap_s");
  o = RgbdSlamOptions();
  o.odometry_sigma_deg = 0.0;
  ExpectError([&] { RgbdSlam slam(context, k, o); }, Error::Category::kInvalidArgument,
              "odometry_sigma_deg");
  o = RgbdSlamOptions();
  o.loop.max_iterations.clear();
  ExpectError([&] { RgbdSlam slam(context, k, o); }, Error::Category::kInvalidArgument,
              "loop.max_iterations");
  // A frame of another size, and a timestamp that goes back: the odometry's errors.
  const Sequence& s = RoomCircuit();
  RgbdSlam slam(context, s.intrinsics, SyntheticOptions(true));
  slam.Track(s.rgb[0], s.depth[0], 1.0);
  ExpectError([&] { slam.Track(RgbImage(64, 48), DepthImageU16(64, 48), 2.0); },
              Error::Category::kInvalidArgument, "64x48");
  ExpectError([&] { slam.Track(s.rgb[1], s.depth[1], 0.5); }, Error::Category::kInvalidArgument,
              "does not follow");
  // The SLAM goes on after a refused call, and Finish() may be called more than once.
  slam.Track(s.rgb[1], s.depth[1], 1.1);
  slam.Finish();
  slam.Finish();
  EXPECT_EQ(slam.trajectory().size(), 2u);
}

// Real TUM folders, CPU backend, against the ground truth at the colour timestamps: on the 15 Hz
// part (the camera sweeps the desk again and again) closing loops lowers the ATE and both RPEs
// below the odometry's, and no accepted loop is false (its relative pose more than 5 cm or 3 deg
// from the ground truth's); on segment A (2.7 s, no revisit 3 s apart) nothing changes.
struct FolderResult {
  double odometry_ate = 0, slam_ate = 0, odometry_rpe_deg = 0, slam_rpe_deg = 0;
  int accepted = 0, false_loops = 0;
};

FolderResult RunFolder(const std::string& folder) {
  const std::vector<TumFrame> frames = ReadTumRgbdFolder(folder, folder + "/associations.txt");
  RgbdSlam slam(SharedContext(Backend::kCpu), TumFreiburg1Intrinsics());
  for (const TumFrame& f : frames) {
    slam.Track(ReadRgbPng(f.rgb_path), ReadDepthPng(f.depth_path), f.rgb_timestamp_s);
  }
  slam.Finish();
  const Trajectory gt = ReadTumTrajectory(folder + "/groundtruth.txt");
  TrajectoryEvaluationOptions eval;
  eval.match = GroundTruthMatch::kInterpolated;
  FolderResult r;
  r.odometry_ate = ComputeAte(gt, slam.odometry_trajectory(), eval).translation_m.rmse;
  r.slam_ate = ComputeAte(gt, slam.trajectory(), eval).translation_m.rmse;
  r.odometry_rpe_deg =
      ComputeRpe(gt, slam.odometry_trajectory(), 1.0, DeltaUnit::kSeconds, eval).rotation_deg.rmse;
  r.slam_rpe_deg =
      ComputeRpe(gt, slam.trajectory(), 1.0, DeltaUnit::kSeconds, eval).rotation_deg.rmse;
  for (const SlamLoop& l : slam.loops()) {
    if (!l.verification.accepted) continue;
    ++r.accepted;
    Eigen::Isometry3d a, b;
    if (!InterpolatePose(gt, l.candidate_timestamp_s, 0.02, &a) ||
        !InterpolatePose(gt, l.query_timestamp_s, 0.02, &b)) {
      continue;
    }
    const PoseError e = Compare(a.inverse() * b, l.verification.T_candidate_query);
    r.false_loops += e.translation_m > 0.05 || e.rotation_deg > 3.0 ? 1 : 0;
  }
  std::printf(
      "[%s] %d loops accepted, %d false; ATE odometry %.4f m, SLAM %.4f m; RPE %.3f -> "
      "%.3f deg/s\n",
      folder.substr(folder.rfind('/') + 1).c_str(), r.accepted, r.false_loops, r.odometry_ate,
      r.slam_ate, r.odometry_rpe_deg, r.slam_rpe_deg);
  return r;
}

TEST(RgbdSlamRealTest, LoopsOnTheRevisitingSequenceLowerTheError) {
  if (kSanitizerBuild) GTEST_SKIP() << "accuracy on real sequences: release build only";
  const std::string mid = SharedDataFolder("tum_fr1_rpy_mid_15hz");
  const std::string seg_a = SharedDataFolder("tum_fr1_rpy_seg_a");
  if (!std::ifstream(mid + "/associations.txt").good()) {
    GTEST_SKIP() << mid << " is not here (set VKSLAM_SHARED_DATA to the shared data folder)";
  }
  const FolderResult r = RunFolder(mid);
  EXPECT_GE(r.accepted, 10);
  EXPECT_EQ(r.false_loops, 0);
  EXPECT_LT(r.slam_ate, r.odometry_ate);
  EXPECT_LT(r.slam_ate, 0.020);  // DVO-SLAM's ATE on the whole fr1/rpy
  EXPECT_LT(r.slam_rpe_deg, r.odometry_rpe_deg);
  if (std::ifstream(seg_a + "/associations.txt").good()) {
    const FolderResult a = RunFolder(seg_a);
    EXPECT_EQ(a.false_loops, 0);
    EXPECT_LE(a.slam_ate, a.odometry_ate + 1e-6);
  }
}

}  // namespace
}  // namespace vkslam
