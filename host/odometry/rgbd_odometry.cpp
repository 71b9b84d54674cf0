// Frame-to-keyframe RGB-D odometry over DenseRgbdAlignment and SolveDenseAlignment.
#include "vkslam/host/odometry/rgbd_odometry.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/kernels/core/rigid_transform.h"

namespace vkslam {
namespace {

double Milliseconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since).count();
}

// One pair of frames as the solver's problem: each evaluation is one DenseRgbdAlignment call.
// A Student-t scale is estimated by the first evaluation of each level (at the pose the level
// starts from) and then held for that level: re-estimating it at every evaluation would change
// the objective between the costs Levenberg-Marquardt compares (at its fixed point the
// Student-t cost sum w r^2 equals the residual count, whatever the pose).
class RgbdPairProblem : public DenseAlignmentProblem {
 public:
  RgbdPairProblem(DenseRgbdAlignment& alignment, const RgbdFrame& reference,
                  const RgbdFrame& current, const RgbdAlignmentOptions& options)
      : alignment_(alignment), reference_(reference), current_(current), options_(options) {}
  int levels() const override { return std::min(reference_.levels(), current_.levels()); }
  NormalEquations Evaluate(int level, const Eigen::Isometry3d& T_current_reference) override {
    if (level != level_) {
      level_ = level;
      level_options_ = options_;
    }
    const RgbdTermEquations e =
        alignment_.Evaluate(reference_, current_, level, T_current_reference, level_options_);
    HoldScale(e.photometric_sigma, &level_options_.photometric);
    HoldScale(e.geometric_sigma, &level_options_.geometric);
    if (level == 0) {
      if (finest_.size() == 4) finest_.erase(finest_.begin());
      finest_.push_back({T_current_reference.matrix(), e});
    }
    return e.combined;
  }

  // The terms of the finest level at T (the solver's solution), from the last evaluations or
  // evaluated now.
  RgbdTermEquations FinestAt(const Eigen::Isometry3d& T) {
    for (const auto& [pose, terms] : finest_) {
      if (pose == T.matrix()) return terms;
    }
    return alignment_.Evaluate(reference_, current_, 0, T, level_ == 0 ? level_options_ : options_);
  }

 private:
  static void HoldScale(float sigma, RobustWeighting* w) {
    if (w->loss == RobustLoss::kStudentT && w->estimate_scale && sigma > 0.0f) {
      w->sigma = sigma;
      w->estimate_scale = false;
    }
  }

  DenseRgbdAlignment& alignment_;
  const RgbdFrame& reference_;
  const RgbdFrame& current_;
  const RgbdAlignmentOptions& options_;
  RgbdAlignmentOptions level_options_;
  int level_ = -1;
  std::vector<std::pair<Eigen::Matrix4d, RgbdTermEquations>> finest_;  // the last evaluations
};

// Overlap checks on the finest level at the solution: a solve can converge on frames that do
// not overlap (every reference pixel still lands in the image), so the fit itself must be good.
void CheckOverlap(const RgbdTermEquations& terms, const RgbdOdometryOptions& options,
                  DenseSolveResult* solve) {
  auto refuse = [&](const std::string& why) {
    solve->failed = true;
    solve->failure = DenseSolveFailure::kTooFewInliers;
    solve->message = why;
  };
  const AlignmentTerms mode = options.alignment.terms;
  if (mode != AlignmentTerms::kGeometric &&
      terms.photometric_sigma > options.max_photometric_sigma) {
    refuse("photometric residual scale " + std::to_string(terms.photometric_sigma) +
           " > max_photometric_sigma " + std::to_string(options.max_photometric_sigma) +
           ": the frames do not overlap");
  }
  if (mode != AlignmentTerms::kPhotometric) {
    const NormalEquations& g = terms.geometric;
    const double ratio = g.candidates > 0 ? double(g.count) / double(g.candidates) : 0.0;
    if (ratio < options.min_geometric_inlier_ratio) {
      refuse("geometric inlier ratio " + std::to_string(ratio) + " < min_geometric_inlier_ratio " +
             std::to_string(options.min_geometric_inlier_ratio) + ": the frames do not overlap");
    }
  }
}

}  // namespace

std::string RgbdOdometryOptions::Validate() const {
  return FieldCheck("RgbdOdometryOptions")
      .Nested("frame", frame.Validate())
      .Nested("alignment", alignment.Validate())
      .Nested("solver", solver.Validate())
      .Rule(keyframe_max_translation_m > 0.0, "keyframe_max_translation_m",
            keyframe_max_translation_m, "must be > 0")
      .Rule(keyframe_max_rotation_deg > 0.0, "keyframe_max_rotation_deg", keyframe_max_rotation_deg,
            "must be > 0")
      .InClosed("keyframe_min_inlier_ratio", keyframe_min_inlier_ratio, 0.0, 1.0)
      .Rule(max_photometric_sigma > 0.0, "max_photometric_sigma", max_photometric_sigma,
            "must be > 0 (infinity disables the check)")
      .InClosed("min_geometric_inlier_ratio", min_geometric_inlier_ratio, 0.0, 1.0)
      .problem();
}

RgbdFrameOptions WideBaselineFrameDefaults(int width, int height, const RgbdFrameOptions& base) {
  constexpr int kMaxLevels = 6;
  constexpr int kMinCoarsestSide = 15;
  RgbdFrameOptions o = base;
  o.levels = 1;
  int side = std::min(width, height);
  while (o.levels < kMaxLevels && (side + 1) / 2 >= kMinCoarsestSide) {
    side = (side + 1) / 2;
    ++o.levels;
  }
  return o;
}

DenseSolverOptions WideBaselineSolverDefaults() {
  DenseSolverOptions o;
  o.max_iterations = {10};
  o.max_translation_m = INFINITY;
  o.max_rotation_deg = INFINITY;
  return o;
}

DenseSolveResult AlignRgbdFrames(DenseRgbdAlignment& alignment, const RgbdFrame& reference,
                                 const RgbdFrame& current, const Eigen::Isometry3d& T_initial,
                                 const RgbdAlignmentOptions& alignment_options,
                                 const DenseSolverOptions& solver_options,
                                 RgbdTermEquations* finest_terms) {
  ThrowIfInvalid(alignment_options.Validate());
  RgbdPairProblem problem(alignment, reference, current, alignment_options);
  const DenseSolveResult result = SolveDenseAlignment(problem, T_initial, solver_options);
  if (finest_terms != nullptr && !result.failed) {
    *finest_terms = problem.FinestAt(result.T_current_reference);
  }
  return result;
}

RgbdOdometry::RgbdOdometry(Context& context, const PinholeIntrinsics& intrinsics,
                           const RgbdOdometryOptions& options)
    : context_(context), intrinsics_(intrinsics), options_(options), alignment_(context) {
  intrinsics.Validate();
  ThrowIfInvalid(options.Validate());
}

RgbdOdometry::~RgbdOdometry() = default;

OdometryFrameResult RgbdOdometry::Track(const RgbImage& rgb, const DepthImageU16& depth,
                                        double timestamp_s) {
  if (!std::isfinite(timestamp_s) ||
      (!trajectory_.empty() && !(timestamp_s > trajectory_.back().timestamp_s))) {
    ThrowInvalidArgument("RgbdOdometry::Track: timestamp " + std::to_string(timestamp_s) +
            " does not follow the previous frame's " +
            (trajectory_.empty() ? std::string("(none)")
                                 : std::to_string(trajectory_.back().timestamp_s)));
  }
  if (keyframe_ && (rgb.width != width_ || rgb.height != height_)) {
    ThrowInvalidArgument("RgbdOdometry::Track: frame of " + std::to_string(rgb.width) + "x" +
            std::to_string(rgb.height) + " after frames of " + std::to_string(width_) + "x" +
            std::to_string(height_));
  }
  OdometryFrameResult result;
  result.timestamp_s = timestamp_s;
  const auto frame_start = std::chrono::steady_clock::now();
  // The frame last dropped lends its memory (no image-sized allocation per frame).
  RgbdFrame frame = spare_ ? std::move(*spare_) : RgbdFrame(context_, rgb, depth, intrinsics_, options_.frame);
  if (spare_) {
    spare_.reset();
    frame.Reset(context_, rgb, depth, intrinsics_, options_.frame);
  }
  result.frame_ms = Milliseconds(frame_start);

  if (!keyframe_) {
    width_ = rgb.width;
    height_ = rgb.height;
    keyframe_.emplace(std::move(frame));
    T_world_keyframe_ = Eigen::Isometry3d::Identity();
    result.first = result.tracked = result.new_keyframe = true;
    trajectory_.push_back({timestamp_s, result.T_world_camera});
    return result;
  }

  const Eigen::Isometry3d T_world_last = trajectory_.back().T_world_camera;
  const Eigen::Isometry3d T_world_predicted =
      options_.constant_velocity ? T_world_last * velocity_ : T_world_last;
  const Eigen::Isometry3d T_initial = T_world_predicted.inverse() * T_world_keyframe_;

  const auto solve_start = std::chrono::steady_clock::now();
  RgbdPairProblem problem(alignment_, *keyframe_, frame, options_.alignment);
  result.solve = SolveDenseAlignment(problem, T_initial, options_.solver);
  if (!result.solve.failed) {
    const RgbdTermEquations terms = problem.FinestAt(result.solve.T_current_reference);
    result.photometric_sigma = terms.photometric_sigma;
    const NormalEquations& g = terms.geometric;
    result.geometric_inlier_ratio = g.candidates > 0 ? double(g.count) / double(g.candidates) : 0.0;
    CheckOverlap(terms, options_, &result.solve);
  }
  result.solve_ms = Milliseconds(solve_start);
  result.tracked = !result.solve.failed;
  if (result.tracked) {
    result.T_frame_keyframe = result.solve.T_current_reference;
    result.T_world_camera = T_world_keyframe_ * result.T_frame_keyframe.inverse();
    result.new_keyframe =
        result.T_frame_keyframe.translation().norm() > options_.keyframe_max_translation_m ||
        RotationAngleDeg(result.T_frame_keyframe.rotation()) > options_.keyframe_max_rotation_deg ||
        result.solve.inlier_ratio < options_.keyframe_min_inlier_ratio;
  } else {
    result.T_world_camera = T_world_predicted;
    result.T_frame_keyframe = T_initial;
    result.new_keyframe = true;
  }
  velocity_ = T_world_last.inverse() * result.T_world_camera;
  if (result.new_keyframe) {
    spare_.emplace(std::move(*keyframe_));
    keyframe_.emplace(std::move(frame));
    T_world_keyframe_ = result.T_world_camera;
  } else {
    spare_.emplace(std::move(frame));
  }
  trajectory_.push_back({timestamp_s, result.T_world_camera});
  return result;
}

}  // namespace vkslam
