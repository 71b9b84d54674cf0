// How many distinct ground-truth poses an ATE / RPE association used
// (host/evaluation/trajectory_evaluation.h), the number `vkslam eval` judges degeneracy by.
#include <gtest/gtest.h>

#include "vkslam/host/evaluation/trajectory_evaluation.h"

namespace vkslam::testing {
namespace {

// A camera moving along x at 1 m/s, sampled at `hz` for `seconds` from t0.
Trajectory Line(double t0, double hz, double seconds) {
  Trajectory out;
  for (int k = 0; k / hz <= seconds + 1e-9; ++k) {
    StampedPose p;
    p.timestamp_s = t0 + k / hz;
    p.T_world_camera.translation() = Eigen::Vector3d(k / hz, 0.0, 0.0);
    out.push_back(p);
  }
  return out;
}

TEST(Association, OverlappingTrajectoriesUseOneGroundTruthPosePerEstimate) {
  const Trajectory gt = Line(100.0, 30.0, 3.0), est = Line(100.0, 30.0, 3.0);
  const AbsoluteTrajectoryError ate = ComputeAte(gt, est);
  EXPECT_EQ(ate.distinct_ground_truth_poses, ate.pairs.size());
  TrajectoryEvaluationOptions interpolated;
  interpolated.match = GroundTruthMatch::kInterpolated;
  const AbsoluteTrajectoryError ate_i = ComputeAte(gt, est, interpolated);
  EXPECT_EQ(ate_i.distinct_ground_truth_poses, ate_i.pairs.size());
  // RPE per frame: pairs (i, i+1), so the ends cover pairs + 1 poses.
  const RelativePoseError rpe = ComputeRpe(gt, est, 1.0, DeltaUnit::kFrames);
  EXPECT_EQ(rpe.distinct_ground_truth_poses, rpe.pairs.size() + 1);
}

TEST(Association, AShiftedEstimateWithAHugeWindowSharesOnePose) {
  // 5000 s later: with a 1e9 s window every estimate's nearest ground-truth pose is the last.
  const Trajectory gt = Line(100.0, 30.0, 3.0), est = Line(5100.0, 30.0, 3.0);
  TrajectoryEvaluationOptions o;
  o.max_time_difference_s = 1e9;
  const RelativePoseError rpe = ComputeRpe(gt, est, 1.0, DeltaUnit::kFrames, o);
  EXPECT_GT(rpe.pairs.size(), 80u);
  EXPECT_EQ(rpe.distinct_ground_truth_poses, 1u);
}

}  // namespace
}  // namespace vkslam::testing
