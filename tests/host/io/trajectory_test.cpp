// TUM trajectories, timestamp association, and ATE / RPE against cases with known answers and
// the bundled fr1/rpy ground truth.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>

#include "vkslam/tests/support/test_support.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/io/trajectory.h"
#include "vkslam/host/evaluation/trajectory_evaluation.h"
#include "vkslam/host/io/tum_dataset.h"

namespace vkslam::testing {
namespace {

std::string WriteText(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

Eigen::Isometry3d Pose(const Eigen::Vector3d& axis_angle, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (axis_angle.norm() > 0) T.linear() = Eigen::AngleAxisd(axis_angle.norm(), axis_angle.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

// A camera moving at `speed` m/s along x (no rotation), sampled at `hz` from t0 for `seconds`.
Trajectory Straight(double t0, double hz, double seconds, double speed) {
  Trajectory out;
  for (int k = 0; k * (1.0 / hz) <= seconds + 1e-9; ++k) {
    const double t = t0 + k / hz;
    out.push_back({t, Pose(Eigen::Vector3d::Zero(), Eigen::Vector3d(speed * (t - t0), 0, 0))});
  }
  return out;
}

Trajectory Transformed(const Trajectory& in, const Eigen::Isometry3d& T) {
  Trajectory out = in;
  for (StampedPose& p : out) p.T_world_camera = T * p.T_world_camera;
  return out;
}

TEST(Trajectory, AssociationIsGreedyByTimeDifferenceLikeTheTumTool) {
  // Candidates under 0.02 s: (0,0) 0.011, (1,0) 0.019, (1,1) 0.001, (1,2) 0.017, (2,2) 0.003.
  // Greedy by difference: (1,1), (2,2), (0,0); the others reuse an index. b[3] matches nothing.
  const auto m = AssociateTimestamps({0.0, 0.03, 0.05}, {0.011, 0.029, 0.047, 0.2});
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(m[0], std::make_pair(size_t(0), size_t(0)));
  EXPECT_EQ(m[1], std::make_pair(size_t(1), size_t(1)));
  EXPECT_EQ(m[2], std::make_pair(size_t(2), size_t(2)));
  // One a, two b: the nearer wins wherever it is in the list; 0.02 itself is not "within".
  EXPECT_EQ(AssociateTimestamps({1.0}, {1.005, 0.996}),
            (std::vector<std::pair<size_t, size_t>>{{0, 1}}));
  EXPECT_TRUE(AssociateTimestamps({1.0}, {1.02}).empty());
  // The offset moves b: a = b + offset.
  EXPECT_EQ(AssociateTimestamps({1.5}, {1.0}, 0.02, 0.5).size(), 1u);
  EXPECT_TRUE(AssociateTimestamps({}, {1.0}).empty());
}

TEST(Trajectory, TumFilesRoundTripAndBadLinesAreNamed) {
  Trajectory poses;
  for (int k = 0; k < 20; ++k) {
    poses.push_back({1305031229.5 + 0.033 * k,
                     Pose(Eigen::Vector3d(0.1 * k, -0.05 * k, 0.3), Eigen::Vector3d(k, -2.0 * k, 0.5))});
  }
  const std::string path = ::testing::TempDir() + "trajectory_roundtrip.txt";
  WriteTumTrajectory(path, poses);
  const Trajectory back = ReadTumTrajectory(path);
  ASSERT_EQ(back.size(), poses.size());
  for (size_t k = 0; k < poses.size(); ++k) {
    EXPECT_NEAR(back[k].timestamp_s, poses[k].timestamp_s, 1e-6);
    EXPECT_LT((back[k].T_world_camera.translation() - poses[k].T_world_camera.translation()).norm(), 1e-7);
    EXPECT_LT(Eigen::AngleAxisd(back[k].T_world_camera.rotation().transpose() *
                                poses[k].T_world_camera.rotation()).angle(),
              1e-7);
  }
  const Trajectory gt = ReadTumTrajectory(DataPath("tum_fr1_rpy/groundtruth.txt"));
  ASSERT_EQ(gt.size(), 364u);  // the file's 364 pose lines
  EXPECT_DOUBLE_EQ(gt.front().timestamp_s, 1305031229.0331);
  EXPECT_NEAR(gt.front().T_world_camera.translation().x(), 1.3047, 1e-12);

  // A header line that lost its '#' (as in some copies of the TUM files) is still a header,
  // but only before the first pose.
  EXPECT_EQ(ReadTumTrajectory(WriteText("th.txt", "# c\ntimestamp tx ty tz qx qy qz qw\n1 0 0 0 0 0 0 1\n")).size(), 1u);
  ExpectError([&] { ReadTumTrajectory(WriteText("th2.txt", "1 0 0 0 0 0 0 1\ntimestamp tx\n")); },
              Error::Category::kInvalidArgument, "line 2");

  const std::string header = "# comment\n1 0 0 0 0 0 0 1\n";
  ExpectError([&] { ReadTumTrajectory(WriteText("t7.txt", header + "2 0 0 0 0 0 1\n")); },
                Error::Category::kInvalidArgument, "line 3: expected 8 numbers");
  ExpectError([&] { ReadTumTrajectory(WriteText("t9.txt", header + "2 0 0 0 0 0 0 1 9\n")); },
                Error::Category::kInvalidArgument, "line 3");
  ExpectError([&] { ReadTumTrajectory(WriteText("tq.txt", header + "2 0 0 0 0 0 0 0\n")); },
                Error::Category::kInvalidArgument, "line 3: quaternion");
  ExpectError([&] { ReadTumTrajectory(WriteText("tn.txt", header + "2 nan 0 0 0 0 0 1\n")); },
                Error::Category::kInvalidArgument, "line 3: non-finite");
  ExpectError([&] { ReadTumTrajectory(WriteText("tt.txt", header + "1 0 0 0 0 0 0 1\n")); },
                Error::Category::kInvalidArgument, "line 3: timestamp");
  ExpectError([&] { ReadTumTrajectory("/nonexistent/trajectory.txt"); }, Error::Category::kIo,
                "/nonexistent/trajectory.txt");
  ExpectError([&] { WriteTumTrajectory("/nonexistent/dir/out.txt", poses); }, Error::Category::kIo,
                "/nonexistent/dir/out.txt");
}

TEST(Trajectory, ParsesBytesAndNamesTheInput) {
  const std::string text = "# c\n1 0 0 0 0 0 0 1\n2 1 2 3 0 0 0 2\n";
  const Trajectory t =
      ParseTumTrajectory(reinterpret_cast<const uint8_t*>(text.data()), text.size(), "mem");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[1].T_world_camera.translation(), Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(t[1].T_world_camera.linear().isIdentity(1e-12));  // quaternion normalised
  // Only `size` bytes are read: the cut second line is malformed.
  ExpectError([&] { ParseTumTrajectory(reinterpret_cast<const uint8_t*>(text.data()),
                                       text.size() - 5, "mem"); },
              Error::Category::kInvalidArgument, "TUM trajectory 'mem' line 3: expected 8");
  const std::string nul("1 0 0 0 0 0 0 1\0x\n", 18);
  ExpectError([&] { ParseTumTrajectory(reinterpret_cast<const uint8_t*>(nul.data()), nul.size(),
                                       "mem"); },
              Error::Category::kInvalidArgument, "line 1");
  EXPECT_TRUE(ParseTumTrajectory(nullptr, 0, "empty").empty());
  ExpectError([&] { ReadTumTrajectory(::testing::TempDir()); }, Error::Category::kIo,
              "is a directory");
}

TEST(Trajectory, WriteErrorsGiveTheReason) {
  const Trajectory poses = Straight(10.0, 10.0, 1.0, 0.5);
  ExpectError([&] { WriteTumTrajectory("/dev/full", poses); }, Error::Category::kIo,
              "No space left on device");
}

TEST(Trajectory, InterpolationIsLinearAndSlerpWithinTheGap) {
  const Trajectory t = {{0.0, Pose(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0))},
                        {1.0, Pose(Eigen::Vector3d(0, 0, 0.8), Eigen::Vector3d(2, 0, 0))}};
  Eigen::Isometry3d p;
  ASSERT_TRUE(InterpolatePose(t, 0.25, 1.0, &p));
  EXPECT_NEAR(p.translation().x(), 0.5, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(p.rotation()).angle(), 0.2, 1e-12);
  ASSERT_TRUE(InterpolatePose(t, 1.0, 0.01, &p));  // an exact timestamp needs no neighbour
  EXPECT_NEAR(p.translation().x(), 2.0, 1e-12);
  EXPECT_FALSE(InterpolatePose(t, 0.5, 0.4, &p));  // both neighbours 0.5 s away
  EXPECT_FALSE(InterpolatePose(t, -0.1, 1.0, &p));
  EXPECT_FALSE(InterpolatePose(t, 1.1, 1.0, &p));
}

TEST(Trajectory, AteIsZeroForARigidlyMovedCopyAndInvariantUnderIt) {
  const Trajectory gt = ReadTumTrajectory(DataPath("tum_fr1_rpy/groundtruth.txt"));
  const Eigen::Isometry3d T = Pose(Eigen::Vector3d(0.3, -1.2, 0.4), Eigen::Vector3d(5, -3, 2));
  // The estimate 3 ms after every ground-truth pose: nearest matching pairs each with its pose.
  Trajectory est = Transformed(gt, T);
  for (StampedPose& p : est) p.timestamp_s += 0.003;
  const AbsoluteTrajectoryError ate = ComputeAte(gt, est);
  EXPECT_EQ(ate.translation_m.count, gt.size());
  EXPECT_LT(ate.translation_m.rmse, 1e-9);
  EXPECT_LT((ate.T_gt_est.matrix() - T.inverse().matrix()).norm(), 1e-9);
  // Noise on the estimate: the same ATE whether or not the estimate is moved rigidly first.
  Trajectory noisy = gt;
  for (size_t k = 0; k < noisy.size(); ++k) {
    noisy[k].T_world_camera.translation() += 0.01 * Eigen::Vector3d(std::sin(k * 1.7), std::cos(k * 0.9), std::sin(k * 0.3));
  }
  const double a = ComputeAte(gt, noisy).translation_m.rmse;
  const double b = ComputeAte(gt, Transformed(noisy, T)).translation_m.rmse;
  EXPECT_GT(a, 0.003);
  EXPECT_NEAR(a, b, 1e-9);
}

TEST(Trajectory, AteOfAKnownOffsetPattern) {
  // Pairs of poses at x = m with the estimate d above and d below: the best rigid fit is the
  // identity (any tilt or shift adds error to one of each pair), so every error is d.
  Trajectory gt, est;
  const double d = 0.02;
  for (int m = 0; m < 10; ++m) {
    for (int s : {1, -1}) {
      const double t = gt.size() * 0.1;
      gt.push_back({t, Pose(Eigen::Vector3d::Zero(), Eigen::Vector3d(m, 0, 0))});
      est.push_back({t, Pose(Eigen::Vector3d::Zero(), Eigen::Vector3d(m, 0, s * d))});
    }
  }
  const AbsoluteTrajectoryError ate = ComputeAte(gt, est);
  EXPECT_NEAR(ate.translation_m.rmse, d, 1e-12);
  EXPECT_NEAR(ate.translation_m.mean, d, 1e-12);
  EXPECT_NEAR(ate.translation_m.std, 0.0, 1e-9);
  EXPECT_EQ(ate.pairs.size(), 20u);
  // Estimates 25 ms off any ground truth are not matched: too few left is an error.
  Trajectory late = est;
  for (StampedPose& p : late) p.timestamp_s += 0.025;
  ExpectError([&] { ComputeAte(gt, late); }, Error::Category::kInvalidArgument, "0 of 20");
  ExpectError([&] { ComputeAte(gt, est, {GroundTruthMatch::kNearest, 0.0}); },
                Error::Category::kInvalidArgument, "max_time_difference_s");
}

TEST(Trajectory, RpeOfKnownDrifts) {
  // Ground truth 1 m/s along x at 30 Hz for 3 s; the estimate 10 % too fast: 0.1 m per second.
  const Trajectory gt = Straight(100.0, 30.0, 3.0, 1.0);
  const Trajectory fast = Straight(100.0, 30.0, 3.0, 1.1);
  const RelativePoseError rpe = ComputeRpe(gt, fast);
  ASSERT_GT(rpe.pairs.size(), 50u);
  EXPECT_NEAR(rpe.translation_m.rmse, 0.1, 1e-9);
  EXPECT_NEAR(rpe.translation_m.max, 0.1, 1e-9);
  EXPECT_NEAR(rpe.rotation_deg.max, 0.0, 1e-6);
  for (const auto& p : rpe.pairs) EXPECT_NEAR(p.interval_s, 1.0, 1e-9);
  // Per frame: 0.1 / 30 m; the last pair (ending at the last pose) is left out, as the tool does.
  const RelativePoseError per_frame = ComputeRpe(gt, fast, 1.0, DeltaUnit::kFrames);
  EXPECT_EQ(per_frame.pairs.size(), gt.size() - 2);
  EXPECT_NEAR(per_frame.translation_m.rmse, 0.1 / 30.0, 1e-9);
  // A yaw drift of 5 deg/s in the camera frame: 5 deg per second of rotation error.
  Trajectory yaw = gt;
  for (StampedPose& p : yaw) {
    p.T_world_camera = p.T_world_camera * Pose(Eigen::Vector3d(0, 0, 5.0 * M_PI / 180.0 * (p.timestamp_s - 100.0)), Eigen::Vector3d::Zero());
  }
  const RelativePoseError yaw_rpe = ComputeRpe(gt, yaw);
  EXPECT_NEAR(yaw_rpe.rotation_deg.rmse, 5.0, 1e-6);
  EXPECT_NEAR(yaw_rpe.rotation_deg.min, 5.0, 1e-6);
  // An identical estimate has no error, whatever rigid transform its world frame has.
  const RelativePoseError same =
      ComputeRpe(gt, Transformed(gt, Pose(Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(4, 5, 6))));
  EXPECT_LT(same.translation_m.max, 1e-9);
  EXPECT_LT(same.rotation_deg.max, 1e-5);
  ExpectError([&] { ComputeRpe(gt, fast, 0.0); }, Error::Category::kInvalidArgument, "delta");
  ExpectError([&] { ComputeRpe(gt, Straight(500.0, 30.0, 3.0, 1.0)); },
                Error::Category::kInvalidArgument, "has ground truth within");
}

TEST(Trajectory, InterpolatedGroundTruthOnTheRealSequence) {
  // The bundled fr1/rpy ground truth (100 Hz) read at the segment's 80 colour timestamps: an
  // estimate equal to it (moved rigidly) has no error when the ground truth is interpolated,
  // and only the motion within ~5 ms when the nearest ground-truth pose stands in.
  const Trajectory gt = ReadTumTrajectory(DataPath("tum_fr1_rpy/groundtruth.txt"));
  std::ifstream rgb(DataPath("tum_fr1_rpy/rgb.txt"));
  std::string line;
  Trajectory est;
  while (std::getline(rgb, line)) {
    if (line.empty() || line[0] == '#') continue;
    const double t = std::stod(line.substr(0, line.find(' ')));
    Eigen::Isometry3d pose;
    ASSERT_TRUE(InterpolatePose(gt, t, 0.02, &pose)) << t;
    est.push_back({t, pose});
  }
  ASSERT_EQ(est.size(), 80u);
  const Trajectory moved = Transformed(est, Pose(Eigen::Vector3d(0.2, 0.1, -0.3), Eigen::Vector3d(1, 1, 1)));
  const TrajectoryEvaluationOptions interpolated{GroundTruthMatch::kInterpolated, 0.02};
  EXPECT_LT(ComputeAte(gt, moved, interpolated).translation_m.rmse, 1e-9);
  const RelativePoseError rpe = ComputeRpe(gt, moved, 1.0, DeltaUnit::kSeconds, interpolated);
  EXPECT_LT(rpe.translation_m.max, 1e-9);
  EXPECT_LT(rpe.rotation_deg.max, 1e-5);
  const AbsoluteTrajectoryError nearest = ComputeAte(gt, moved);
  EXPECT_EQ(nearest.translation_m.count, 80u);
  EXPECT_GT(nearest.translation_m.rmse, 0.0);
  EXPECT_LT(nearest.translation_m.rmse, 0.005);
}

TEST(TumDataset, FolderPairsColourAndDepthAsTheBenchmarksAssociationDoes) {
  // The bundled fr1/rpy lists (80 colour and 80 depth frames) against the segment's
  // associations.txt (nearest depth per colour frame, all under 0.02 s).
  const std::string folder = DataPath("tum_fr1_rpy");
  const std::vector<TumFrame> paired = ReadTumRgbdFolder(folder);
  const std::vector<TumFrame> listed = ReadTumRgbdFolder(folder, folder + "/associations.txt");
  ASSERT_EQ(paired.size(), 80u);
  ASSERT_EQ(listed.size(), 80u);
  for (size_t k = 0; k < paired.size(); ++k) {
    EXPECT_EQ(paired[k].rgb_timestamp_s, listed[k].rgb_timestamp_s) << k;
    EXPECT_EQ(paired[k].depth_timestamp_s, listed[k].depth_timestamp_s) << k;
    EXPECT_EQ(paired[k].rgb_path, listed[k].rgb_path) << k;
    EXPECT_EQ(paired[k].depth_path, listed[k].depth_path) << k;
    EXPECT_LT(std::abs(paired[k].rgb_timestamp_s - paired[k].depth_timestamp_s), 0.02) << k;
  }
  EXPECT_EQ(paired[0].depth_path, folder + "/depth/1305031229.528784.png");
  std::ifstream first(paired[0].depth_path);
  EXPECT_TRUE(first.good()) << "the bundled first depth frame is where the list says";
  // A tighter window drops the pairs further apart than it.
  size_t within_5ms = 0;
  for (const TumFrame& f : listed) within_5ms += std::abs(f.rgb_timestamp_s - f.depth_timestamp_s) < 0.005;
  EXPECT_EQ(ReadTumRgbdFolder(folder, "", 0.005).size(), within_5ms);
}

TEST(TumDataset, BadListsAreNamed) {
  ExpectError([] { ReadTumRgbdFolder("/nonexistent/folder"); }, Error::Category::kIo,
              "/nonexistent/folder/rgb.txt");
  ExpectError([] { ReadTumList(WriteText("list3.txt", "# c\n1.0 rgb/a.png\n2.0\n")); },
              Error::Category::kInvalidArgument, "line 3: expected 'timestamp path'");
  EXPECT_EQ(ReadTumList(WriteText("listh.txt", "# c\ntimestamp filename\n1.0 rgb/a.png\n")).size(), 1u);
  ExpectError([] { ReadTumList(WriteText("listh2.txt", "1.0 rgb/a.png\ntimestamp filename\n")); },
              Error::Category::kInvalidArgument, "line 2");
  ExpectError([] { ReadTumList(WriteText("listx.txt", "1.0x rgb/a.png\n")); },
              Error::Category::kInvalidArgument, "line 1: '1.0x' is not a timestamp");
  ExpectError([] { ReadTumRgbdFolder("", WriteText("assoc.txt", "1 a.png 1 b.png\n1 a.png\n")); },
              Error::Category::kInvalidArgument, "line 2: expected 't_rgb rgb_path t_depth depth_path'");
  ExpectError([] { ReadTumRgbdFolder(DataPath("tum_fr1_rpy"), "", 0.0); },
              Error::Category::kInvalidArgument, "max_difference_s");
}

}  // namespace
}  // namespace vkslam::testing
