// Dense RGB-D odometry: frame-to-keyframe tracking with the photometric, geometric or hybrid
// terms of kernels/rgbd/rgbd_alignment.h, poses solved by host/solvers/dense_pose_solver.h.
//
// Per frame: the colour and depth images become a device-resident RgbdFrame (uploaded once);
// the pose relative to the current keyframe, T_frame_keyframe, is solved coarse to fine from a
// constant-velocity guess (the last frame-to-frame motion applied again); the frame's pose in
// the world is T_world_frame = T_world_keyframe * T_frame_keyframe^-1 (T_world_camera, the TUM
// trajectory convention; the first frame defines the world: identity).
//
// Failure: when the solver flags its result (too few inliers, diverged, degenerate, non-finite)
// or the fit at the solution shows no overlap (max_photometric_sigma,
// min_geometric_inlier_ratio), the update is refused: the frame gets the constant-velocity prediction, is reported with
// tracked = false, and becomes the new keyframe (the old one no longer overlaps it usefully).
//
// Keyframes: after a tracked frame, it becomes the keyframe when its motion from the keyframe
// exceeds keyframe_max_translation_m or keyframe_max_rotation_deg, or its inlier ratio (the
// overlap: residuals / valid reference pixels, finest level) falls below
// keyframe_min_inlier_ratio.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "vkslam/engine/context.h"
#include "vkslam/host/io/trajectory.h"
#include "vkslam/host/solvers/dense_pose_solver.h"
#include "vkslam/kernels/rgbd/rgbd_alignment.h"
#include "vkslam/kernels/rgbd/rgbd_frame.h"

namespace vkslam {

// Odometry's solver defaults: one iteration at full resolution, where each costs most, after the
// coarser levels converged, and a looser cost tolerance. On fr1/rpy segment A (hybrid, CPU):
// 10 iterations per level and 1e-6 gave ATE 0.0206 m, RPE 0.0465 m/s 2.431 deg/s with 44
// evaluations per frame; 1 / 4 / 4 / 4 and 1e-3 give 0.0193 m, 0.0461 m/s, 2.419 deg/s with 15.
inline DenseSolverOptions OdometrySolverDefaults() {
  DenseSolverOptions o;
  o.max_iterations = {1, 4, 4, 4};
  o.function_tolerance = 1e-3;
  return o;
}

// Presets for pairs far apart (loop candidates, dropped frames, low frame rates: frames a
// second or more apart, aligned from a poor guess). The odometry's four levels and few
// iterations are tuned for consecutive frames; a wide pair needs a coarser start and the
// iterations to walk there. Pyramid: as many levels as keep the coarsest level's shorter side
// at 15 pixels or more (six at VGA: 20 x 15), at most six; the rest as `base`.
RgbdFrameOptions WideBaselineFrameDefaults(int width, int height,
                                           const RgbdFrameOptions& base = {});
// Ten iterations per level (more added nothing on the wide-baseline bench) and no limit on the
// update (the odometry's 0.3 m / 30 degrees would refuse the motions it is meant for).
DenseSolverOptions WideBaselineSolverDefaults();

struct RgbdOdometryOptions {
  RgbdFrameOptions frame;
  RgbdAlignmentOptions alignment;
  DenseSolverOptions solver = OdometrySolverDefaults();
  bool constant_velocity = true;  // false: the initial guess is the last pose
  double keyframe_max_translation_m = 0.05;
  double keyframe_max_rotation_deg = 3.0;
  double keyframe_min_inlier_ratio = 0.7;
  // Overlap checks at the solution (finest level); failing one refuses the update as
  // kTooFewInliers. Photometric and hybrid: the Student-t scale of the intensity residuals
  // (intensity in [0, 1]); geometric and hybrid: associated / valid reference points.
  double max_photometric_sigma = 0.1;       // > 0 (infinity disables)
  double min_geometric_inlier_ratio = 0.1;  // [0, 1] (0 disables)

  // Empty when every field is in range, else the first broken rule naming the field (frame,
  // alignment and solver as "frame.field", ...).
  std::string Validate() const;
};

struct OdometryFrameResult {
  double timestamp_s = 0.0;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_frame_keyframe = Eigen::Isometry3d::Identity();
  bool first = false;         // the first frame: nothing solved
  bool tracked = false;       // the solve was accepted
  bool new_keyframe = false;  // this frame is now the keyframe
  DenseSolveResult solve;     // empty for the first frame
  double photometric_sigma = 0.0;       // at the solution (see max_photometric_sigma)
  double geometric_inlier_ratio = 0.0;  // at the solution (see min_geometric_inlier_ratio)
  double frame_ms = 0.0;      // building the RgbdFrame (upload, pyramid, gradients, normals)
  double solve_ms = 0.0;      // every evaluation and Ceres step
};

class RgbdOdometry {
 public:
  // Throws Error (kInvalidArgument) on bad intrinsics or options.
  RgbdOdometry(Context& context, const PinholeIntrinsics& intrinsics,
               const RgbdOdometryOptions& options = {});
  ~RgbdOdometry();

  // Tracks one frame (colour and registered depth of one size; the same size for every frame).
  // Throws Error (kInvalidArgument) for bad images (see RgbdFrame) or a size change, and for
  // timestamps that do not increase.
  OdometryFrameResult Track(const RgbImage& rgb, const DepthImageU16& depth, double timestamp_s);

  const Trajectory& trajectory() const { return trajectory_; }
  const RgbdOdometryOptions& options() const { return options_; }

 private:
  Context& context_;
  PinholeIntrinsics intrinsics_;
  RgbdOdometryOptions options_;
  DenseRgbdAlignment alignment_;
  std::optional<RgbdFrame> keyframe_;
  std::optional<RgbdFrame> spare_;  // the last frame dropped, rebuilt in place for the next
  Eigen::Isometry3d T_world_keyframe_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d velocity_ = Eigen::Isometry3d::Identity();  // T_last_previous
  Trajectory trajectory_;
  int width_ = 0;
  int height_ = 0;
};

// Solves T_current_reference between two frames (one pair, no keyframes): the building block of
// RgbdOdometry::Track, for callers with their own frame management. For frames far apart, build
// them with WideBaselineFrameDefaults and solve with WideBaselineSolverDefaults.
// `finest_terms`, when given and the solve did not fail, receives the finest level's terms at
// the solution (the photometric sigma and geometric association counts that judge overlap).
DenseSolveResult AlignRgbdFrames(DenseRgbdAlignment& alignment, const RgbdFrame& reference,
                                 const RgbdFrame& current, const Eigen::Isometry3d& T_initial,
                                 const RgbdAlignmentOptions& alignment_options,
                                 const DenseSolverOptions& solver_options,
                                 RgbdTermEquations* finest_terms = nullptr);

}  // namespace vkslam
