// ATE and RPE as the TUM RGB-D benchmark's tools compute them (trajectory_evaluation.h).
#include "vkslam/host/evaluation/trajectory_evaluation.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/host/solvers/closed_form_registration.h"
#include "vkslam/kernels/core/rigid_transform.h"

namespace vkslam {

std::string TrajectoryEvaluationOptions::Validate() const {
  return FieldCheck("TrajectoryEvaluationOptions")
      .NamedValue("match", match, "GroundTruthMatch")
      .Positive("max_time_difference_s", max_time_difference_s)
      .problem();
}

namespace {

std::vector<double> Stamps(const Trajectory& trajectory) {
  std::vector<double> out;
  for (const StampedPose& p : trajectory) out.push_back(p.timestamp_s);
  return out;
}

// Index of the timestamp in sorted `stamps` nearest to t (ties: the earlier), as the TUM
// tools' find_closest_index.
size_t Nearest(const std::vector<double>& stamps, double t) {
  const size_t after = size_t(std::lower_bound(stamps.begin(), stamps.end(), t) - stamps.begin());
  if (after == 0) return 0;
  if (after == stamps.size()) return stamps.size() - 1;
  return t - stamps[after - 1] <= stamps[after] - t ? after - 1 : after;
}

// The ground-truth pose for time t, by the options' rule, and in *index the ground-truth pose it
// came from (interpolation: the one at or after t); false if there is none.
bool GroundTruthAt(const Trajectory& ground_truth, const std::vector<double>& stamps, double t,
                   const TrajectoryEvaluationOptions& o, Eigen::Isometry3d* pose, size_t* index) {
  if (ground_truth.empty()) return false;
  if (o.match == GroundTruthMatch::kInterpolated) {
    *index = size_t(std::lower_bound(stamps.begin(), stamps.end(), t) - stamps.begin());
    return InterpolatePose(ground_truth, t, o.max_time_difference_s, pose);
  }
  const size_t k = Nearest(stamps, t);
  if (std::abs(stamps[k] - t) > o.max_time_difference_s) return false;
  *pose = ground_truth[k].T_world_camera;
  *index = k;
  return true;
}

size_t CountDistinct(std::vector<size_t> indices) {
  std::sort(indices.begin(), indices.end());
  return size_t(std::unique(indices.begin(), indices.end()) - indices.begin());
}

}  // namespace

ErrorStatistics Summarise(std::vector<double> errors) {
  ErrorStatistics s;
  s.count = errors.size();
  if (errors.empty()) return s;
  const double n = double(errors.size());
  double sum = 0.0, sum_sq = 0.0;
  for (double e : errors) sum += e, sum_sq += e * e;
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  s.std = std::sqrt(std::max(0.0, sum_sq / n - s.mean * s.mean));
  std::sort(errors.begin(), errors.end());
  s.min = errors.front();
  s.max = errors.back();
  const size_t mid = errors.size() / 2;
  s.median = errors.size() % 2 == 1 ? errors[mid] : 0.5 * (errors[mid - 1] + errors[mid]);
  return s;
}

AbsoluteTrajectoryError ComputeAte(const Trajectory& ground_truth, const Trajectory& estimate,
                                   const TrajectoryEvaluationOptions& options) {
  ThrowIfInvalid(options.Validate());
  // Matched positions, in estimate order.
  std::vector<double> times;
  std::vector<Eigen::Vector3d> est, gt;
  std::vector<size_t> gt_indices;
  if (options.match == GroundTruthMatch::kNearest) {
    for (const auto& [g, e] : AssociateTimestamps(Stamps(ground_truth), Stamps(estimate),
                                                  options.max_time_difference_s)) {
      times.push_back(estimate[e].timestamp_s);
      est.push_back(estimate[e].T_world_camera.translation());
      gt.push_back(ground_truth[g].T_world_camera.translation());
      gt_indices.push_back(g);
    }
  } else {
    const std::vector<double> stamps = Stamps(ground_truth);
    for (const StampedPose& e : estimate) {
      Eigen::Isometry3d pose;
      size_t g = 0;
      if (!GroundTruthAt(ground_truth, stamps, e.timestamp_s, options, &pose, &g)) continue;
      gt_indices.push_back(g);
      times.push_back(e.timestamp_s);
      est.push_back(e.T_world_camera.translation());
      gt.push_back(pose.translation());
    }
  }
  if (est.size() < 3) {
    ThrowInvalidArgument("ComputeAte: " + std::to_string(est.size()) + " of " + std::to_string(estimate.size()) +
            " estimated poses have a ground-truth pose within " +
            std::to_string(options.max_time_difference_s) + " s; at least 3 are needed");
  }
  AbsoluteTrajectoryError out;
  out.T_gt_est = FitRigidPointToPoint(est, gt).T;  // Horn / Umeyama, as the TUM tools align
  std::vector<double> errors;
  for (size_t k = 0; k < est.size(); ++k) {
    const Eigen::Vector3d aligned = out.T_gt_est * est[k];
    errors.push_back((aligned - gt[k]).norm());
    out.pairs.push_back({times[k], aligned, gt[k], errors.back()});
  }
  out.translation_m = Summarise(errors);
  out.distinct_ground_truth_poses = CountDistinct(gt_indices);
  return out;
}

RelativePoseError ComputeRpe(const Trajectory& ground_truth, const Trajectory& estimate,
                             double delta, DeltaUnit unit,
                             const TrajectoryEvaluationOptions& options) {
  ThrowIfInvalid(options.Validate());
  if (!(delta > 0.0) || !std::isfinite(delta)) {
    ThrowInvalidArgument("ComputeRpe: delta = " + std::to_string(delta) + " must be finite and > 0");
  }
  const std::vector<double> est_stamps = Stamps(estimate), gt_stamps = Stamps(ground_truth);
  std::vector<double> index(estimate.size());
  for (size_t i = 0; i < index.size(); ++i) index[i] = double(i);
  const std::vector<double>& axis = unit == DeltaUnit::kSeconds ? est_stamps : index;
  RelativePoseError out;
  std::vector<double> translations, rotations;
  std::vector<size_t> gt_indices;
  for (size_t i = 0; i < estimate.size(); ++i) {
    const size_t j = Nearest(axis, axis[i] + delta);
    if (j == estimate.size() - 1 || j <= i) continue;  // past the end (the TUM tool's rule)
    Eigen::Isometry3d gt_i, gt_j;
    size_t g_i = 0, g_j = 0;
    if (!GroundTruthAt(ground_truth, gt_stamps, est_stamps[i], options, &gt_i, &g_i) ||
        !GroundTruthAt(ground_truth, gt_stamps, est_stamps[j], options, &gt_j, &g_j)) {
      continue;
    }
    gt_indices.push_back(g_i);
    gt_indices.push_back(g_j);
    const Eigen::Isometry3d est_motion = estimate[i].T_world_camera.inverse() * estimate[j].T_world_camera;
    const Eigen::Isometry3d gt_motion = gt_i.inverse() * gt_j;
    const PoseError e = ComputePoseError(gt_motion, est_motion);  // the paper's eq. (1)
    translations.push_back(e.translation_m);
    rotations.push_back(e.rotation_deg);
    out.pairs.push_back({est_stamps[i], est_stamps[j] - est_stamps[i], translations.back(),
                         rotations.back()});
  }
  if (out.pairs.empty()) {
    ThrowInvalidArgument("ComputeRpe: no pair of estimated poses " + std::to_string(delta) +
            (unit == DeltaUnit::kSeconds ? " s" : " frames") + " apart (of " +
            std::to_string(estimate.size()) + " poses) has ground truth within " +
            std::to_string(options.max_time_difference_s) + " s of both ends");
  }
  out.translation_m = Summarise(translations);
  out.rotation_deg = Summarise(rotations);
  out.distinct_ground_truth_poses = CountDistinct(gt_indices);
  return out;
}

}  // namespace vkslam
