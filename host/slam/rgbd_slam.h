// RGB-D SLAM: the odometry (host/odometry/rgbd_odometry.h) tracks every frame; its keyframes
// become the nodes of a pose graph (host/graph/) joined by the odometry's relative poses; loops
// to older keyframes are found and verified (host/graph/loop_closure.h) and the graph is
// optimised after each accepted loop; every frame's corrected pose follows its keyframe.
//
// Threads. Track() runs the odometry and hands each new keyframe (its images at half resolution,
// its signature and its odometry edge) to a worker thread, which finds candidates, verifies
// them on a context of its own (a Context is not thread-safe), adds the loops it accepts and
// re-optimises the graph (Ceres, warm-started from the current estimate: incremental in the
// sense that a new loop moves the poses from where the last optimisation left them). Tracking
// never waits for it. The worker takes the keyframes in order and decides each from the
// keyframes before it alone, so the graph after Finish() does not depend on timing: the same
// frames give the same result with background = false (everything on the caller's thread).
//
// Graph. Node id k = the k-th keyframe (0 the first frame, held fixed). Edge k-1 -> k: the
// odometry's T_previous_keyframe; a frame whose update was refused (it still becomes a keyframe,
// rgbd_odometry.h) gets a weak edge so the graph stays connected. Loop edges j -> q (j older)
// carry Cauchy losses (PoseGraphOptimizerOptions: init kOdometry, weighting kFull, loop_loss
// kCauchy by default here).
//
// Edge information: diagonal, from a standard deviation per axis for translation and for
// rotation, per kind of edge, not the dense solve's H. Measured on fr1/rpy against the ground
// truth: H (even rescaled so that the odometry edges' chi-square is right) claims loop
// translations far better than they are, because a loop alignment's error is a rotation with
// the translation that keeps the scene in place (about 1.4 cm per degree at desk distance), and
// with H as information closing the loops made the ATE worse (0.0214 -> 0.0233 m on
// tum_fr1_rpy_mid_15hz; with ground-truth loop measurements too). Defaults: odometry 2 mm /
// 0.23 deg (its edges' errors on tum_fr1_rpy_seg_a: median 3.3 mm, 0.35 deg over three axes),
// loops 3 cm / 1 deg (their median errors are 1.6 cm, 1.2 deg, mostly that coupled rotation, so
// the loops correct orientation drift first; see loop_closure.h).
//
// Poses. A frame tracked against keyframe k (or itself a keyframe k) has
// T_world_frame = T_world_k * T_frame_k^-1 with T_world_k the latest optimised pose; keyframes
// the worker has not reached yet move with the last one it has.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "vkslam/engine/context.h"
#include "vkslam/host/graph/loop_closure.h"
#include "vkslam/host/graph/pose_graph.h"
#include "vkslam/host/graph/pose_graph_optimizer.h"
#include "vkslam/host/io/trajectory.h"
#include "vkslam/host/odometry/rgbd_odometry.h"

namespace vkslam {

// Rejected with Error (kInvalidArgument) naming the field when outside the ranges given here.
struct RgbdSlamOptions {
  RgbdOdometryOptions odometry;
  LoopClosureOptions loop;
  PoseGraphOptimizerOptions graph = DefaultSlamGraphOptions();
  // Standard deviations per axis (see "Edge information" above), each > 0.
  double odometry_sigma_m = 0.002;
  double odometry_sigma_deg = 0.23;
  double untracked_sigma_m = 0.1;  // a refused frame's edge: the constant-velocity guess
  double untracked_sigma_deg = 10.0;
  // Loop work every this many keyframes (1: each); >= 1. Consecutive keyframes are a few
  // degrees apart and find the same loops: on tum_fr1_rpy_mid_15hz every second one gives
  // 17 loops instead of 35 for half the work, ATE 0.0191 m instead of 0.0190.
  int loop_keyframe_stride = 2;
  bool background = true;  // the worker thread; false: loop work inside Track()
  // The worker's context (background), on the tracking context's backend.
  ContextOptions loop_context = QuietContext();
  bool loop_closure = true;  // false: odometry only, the graph without loops

  static PoseGraphOptimizerOptions DefaultSlamGraphOptions();
  static ContextOptions QuietContext();
  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

struct SlamFrameResult {
  OdometryFrameResult odometry;
  int keyframe_id = 0;  // the keyframe this frame's pose follows (its own id for a keyframe)
  // The frame's pose as known when Track() returns (the latest optimisation the worker published).
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
};

struct SlamLoop {
  int candidate_id = 0;  // older keyframe
  int query_id = 0;      // newer keyframe
  double candidate_timestamp_s = 0.0;
  double query_timestamp_s = 0.0;
  LoopCandidate candidate;
  LoopVerification verification;
  double verify_ms = 0.0;
};

struct SlamStats {
  int keyframes = 0;
  int candidates = 0;  // loop candidates verified
  int accepted = 0;    // loops added to the graph
  int optimisations = 0;
  double loop_ms = 0.0;      // worker: signatures, frames, candidate search and verification
  double optimise_ms = 0.0;  // worker: graph optimisation
};

class RgbdSlam {
 public:
  // Throws Error (kInvalidArgument) on bad intrinsics or options. With background = true the
  // worker's context is created here, on context.backend().
  RgbdSlam(Context& context, const PinholeIntrinsics& intrinsics,
           const RgbdSlamOptions& options = {});
  ~RgbdSlam();  // stops the worker (pending loop work is dropped unless Finish() ran)
  RgbdSlam(const RgbdSlam&) = delete;
  RgbdSlam& operator=(const RgbdSlam&) = delete;

  // As RgbdOdometry::Track (same errors). An error in the worker is rethrown by the next
  // Track() or by Finish().
  SlamFrameResult Track(const RgbImage& rgb, const DepthImageU16& depth, double timestamp_s);
  // Waits for the worker to take every keyframe handed over and runs the final optimisation.
  // Track() may continue afterwards.
  void Finish();

  // Every frame's pose, corrected by the latest optimisation.
  Trajectory trajectory() const;
  // The odometry alone (every frame).
  const Trajectory& odometry_trajectory() const;
  // The keyframe graph with its latest poses (the nodes the worker has taken).
  PoseGraph graph() const;
  std::vector<SlamLoop> loops() const;  // every verified candidate, accepted or not
  SlamStats stats() const;
  const RgbdSlamOptions& options() const;
  // The worker's context (background), else nullptr: e.g. for its validation messages.
  const Context* loop_context() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vkslam
