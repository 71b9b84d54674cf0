// Trajectory accuracy as the TUM RGB-D benchmark defines it (Sturm et al., IROS 2012, section
// VI; its tools evaluate_ate.py and evaluate_rpe.py): absolute trajectory error (ATE) after a
// least-squares rigid alignment, and relative pose error (RPE) over a fixed interval.
//
// Ground truth is matched to the estimate by nearest timestamp within max_time_difference_s
// (the tools' default 0.02 s; GroundTruthMatch::kNearest), or, with
// GroundTruthMatch::kInterpolated, interpolated at each estimate's timestamp (linear
// translation, slerp rotation, between ground-truth poses at most max_time_difference_s from it).
// Errors: kInvalidArgument when too few poses can be matched (ATE needs 3, RPE one pair) or an
// option is out of range; the message says how many matched.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "vkslam/engine/enum_names.h"
#include "vkslam/host/io/trajectory.h"

namespace vkslam {

// count, RMSE, mean, median, standard deviation (population), min and max of some errors.
struct ErrorStatistics {
  size_t count = 0;
  double rmse = 0.0, mean = 0.0, median = 0.0, std = 0.0, min = 0.0, max = 0.0;
};
ErrorStatistics Summarise(std::vector<double> errors);

enum class GroundTruthMatch { kNearest, kInterpolated };
template <>
struct EnumNames<GroundTruthMatch> {
  static constexpr const char* kWhat = "ground-truth match";
  static constexpr NamedValue<GroundTruthMatch> kTable[] = {
      {GroundTruthMatch::kNearest, "nearest"}, {GroundTruthMatch::kInterpolated, "interpolated"}};
};

struct TrajectoryEvaluationOptions {
  GroundTruthMatch match = GroundTruthMatch::kNearest;
  double max_time_difference_s = 0.02;  // > 0

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

struct AbsoluteTrajectoryError {
  ErrorStatistics translation_m;  // |T_gt_est p_est - p_gt| over matched poses
  // The rigid transform (no scale) that maps the estimate's positions onto the ground truth's
  // in the least-squares sense (Horn 1987; Eigen::umeyama without scaling).
  Eigen::Isometry3d T_gt_est = Eigen::Isometry3d::Identity();
  // Per matched pose: the estimate's timestamp, its aligned position, the ground truth's, the
  // error.
  struct Pair {
    double timestamp_s;
    Eigen::Vector3d aligned, ground_truth;
    double error_m;
  };
  std::vector<Pair> pairs;
  // How many different ground-truth poses the pairs were matched to (for interpolation: the
  // pose after the estimate's timestamp). Nearest matching is one to one, so it equals
  // pairs.size() there; far fewer means a degenerate association (e.g. a huge max difference).
  size_t distinct_ground_truth_poses = 0;
};
AbsoluteTrajectoryError ComputeAte(const Trajectory& ground_truth, const Trajectory& estimate,
                                   const TrajectoryEvaluationOptions& options = {});

enum class DeltaUnit { kSeconds, kFrames };
template <>
struct EnumNames<DeltaUnit> {
  static constexpr const char* kWhat = "delta unit";
  static constexpr NamedValue<DeltaUnit> kTable[] = {{DeltaUnit::kSeconds, "seconds"},
                                                     {DeltaUnit::kFrames, "frames"}};
};

struct RelativePoseError {
  // Over each pair of estimate poses (i, j) with j the pose nearest to t_i + delta (or i +
  // delta frames): E = (T_gt_i^-1 T_gt_j)^-1 (T_est_i^-1 T_est_j) (the paper's eq. 1);
  // translation |t(E)| in metres and rotation angle(E) in degrees per interval (so m/s and
  // deg/s with delta 1 s). As the TUM tool, a pair whose j is the estimate's last pose is left
  // out.
  ErrorStatistics translation_m;
  ErrorStatistics rotation_deg;
  struct Pair {
    double timestamp_s;  // t_i
    double interval_s;   // t_j - t_i
    double translation_m, rotation_deg;
  };
  std::vector<Pair> pairs;
  // How many different ground-truth poses the pairs' two ends were matched to (as in
  // AbsoluteTrajectoryError); fewer than the pairs means several ends share one pose.
  size_t distinct_ground_truth_poses = 0;
};
RelativePoseError ComputeRpe(const Trajectory& ground_truth, const Trajectory& estimate,
                             double delta = 1.0, DeltaUnit unit = DeltaUnit::kSeconds,
                             const TrajectoryEvaluationOptions& options = {});

}  // namespace vkslam
