// `vkslam eval ate|rpe`: trajectory accuracy as the TUM RGB-D benchmark defines it
// (host/evaluation/trajectory_evaluation.h), printed as a table, optionally as JSON and a PNG plot.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_checks.h"
#include "commands.h"
#include "json_file.h"
#include "trajectory_plot.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/io/trajectory.h"
#include "vkslam/host/evaluation/trajectory_evaluation.h"

namespace vkslam {
namespace tools {
namespace {

using Json = nlohmann::ordered_json;

Json StatsJson(const ErrorStatistics& s) {
  return Json{{"count", s.count}, {"rmse", s.rmse}, {"mean", s.mean}, {"median", s.median},
              {"std", s.std},     {"min", s.min},   {"max", s.max}};
}

void PrintStats(const char* name, const char* unit, const ErrorStatistics& s) {
  std::printf("%-22s rmse %10.6f  mean %10.6f  median %10.6f  std %10.6f  min %10.6f  max %10.6f %s\n",
              name, s.rmse, s.mean, s.median, s.std, s.min, s.max, unit);
}

TrajectoryEvaluationOptions OptionsOf(const EvalArgs& args) {
  TrajectoryEvaluationOptions o;
  o.match = args.interpolate ? GroundTruthMatch::kInterpolated : GroundTruthMatch::kNearest;
  o.max_time_difference_s = args.max_time_difference_s;
  return o;
}

// The association behind a result, printed, and refused when degenerate: fewer distinct
// ground-truth poses than half the pairs means many estimates share one ground-truth pose
// (e.g. --max-dt far larger than the trajectories' offset).
void CheckAssociation(size_t pairs, size_t distinct, const EvalArgs& args) {
  std::printf("pairs %zu  distinct ground-truth poses %zu\n", pairs, distinct);
  if (2 * distinct < pairs) {
    ThrowInvalidArgument("degenerate association: the " + std::to_string(pairs) +
                         " pairs use only " + std::to_string(distinct) +
                         " distinct ground-truth poses (fewer than half); do the timestamps of "
                         "--gt and --est overlap? --max-dt = " +
                         std::to_string(args.max_time_difference_s) + " s");
  }
}

Trajectory ReadNonEmptyTrajectory(const std::string& path, const std::string& flag) {
  const Trajectory trajectory = ReadTumTrajectory(path);
  if (trajectory.empty()) ThrowInvalidArgument(flag + " '" + path + "' is empty (no poses)");
  return trajectory;
}

}  // namespace

int RunEvalCommand(const EvalArgs& args) {
  RequireFlag(std::isfinite(args.max_time_difference_s) && args.max_time_difference_s > 0.0,
              "--max-dt", args.max_time_difference_s, "must be finite and > 0 (seconds)");
  RequireFlag(std::isfinite(args.delta) && args.delta > 0.0, "--delta", args.delta,
              "must be finite and > 0");
  OutputFiles outputs({args.ground_truth_path, args.estimate_path});
  outputs.Add(args.json_path, "--json");
  outputs.Add(args.plot_path, "--plot");
  const Trajectory gt = ReadNonEmptyTrajectory(args.ground_truth_path, "--gt");
  const Trajectory est = ReadNonEmptyTrajectory(args.estimate_path, "--est");
  const TrajectoryEvaluationOptions options = OptionsOf(args);
  std::fprintf(stderr, "vkslam eval %s: %zu ground-truth poses, %zu estimated; ground truth %s\n",
               args.metric.c_str(), gt.size(), est.size(),
               args.interpolate ? "interpolated at the estimate's timestamps"
                                : "nearest pose within --max-dt");
  Json json{{"metric", args.metric},
            {"ground_truth", args.ground_truth_path},
            {"estimate", args.estimate_path},
            {"ground_truth_match", args.interpolate ? "interpolated" : "nearest"},
            {"max_time_difference_s", args.max_time_difference_s}};
  std::vector<Eigen::Vector3d> plot_gt, plot_est;
  std::vector<double> times, errors;
  double rmse = 0.0;
  if (args.metric == "ate") {
    const AbsoluteTrajectoryError ate = ComputeAte(gt, est, options);
    CheckAssociation(ate.pairs.size(), ate.distinct_ground_truth_poses, args);
    PrintStats("ATE translation", "m", ate.translation_m);
    json["translation_m"] = StatsJson(ate.translation_m);
    Json alignment = Json::array();
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) alignment.push_back(ate.T_gt_est.matrix()(r, c));
    }
    json["T_gt_est_row_major"] = alignment;
    Json pairs = Json::array();
    for (const auto& p : ate.pairs) {
      pairs.push_back({{"timestamp_s", p.timestamp_s}, {"error_m", p.error_m}});
      plot_gt.push_back(p.ground_truth);
      plot_est.push_back(p.aligned);
      times.push_back(p.timestamp_s);
      errors.push_back(p.error_m);
    }
    json["pairs"] = pairs;
    json["distinct_ground_truth_poses"] = ate.distinct_ground_truth_poses;
    rmse = ate.translation_m.rmse;
  } else {
    const DeltaUnit unit = args.delta_unit == "s" ? DeltaUnit::kSeconds : DeltaUnit::kFrames;
    const RelativePoseError rpe = ComputeRpe(gt, est, args.delta, unit, options);
    CheckAssociation(rpe.pairs.size(), rpe.distinct_ground_truth_poses, args);
    char per[64];
    if (args.delta == 1.0) {
      std::snprintf(per, sizeof(per), "per %s", unit == DeltaUnit::kSeconds ? "s" : "frame");
    } else {
      std::snprintf(per, sizeof(per), "per %g %s", args.delta, unit == DeltaUnit::kSeconds ? "s" : "frames");
    }
    PrintStats("RPE translation", (std::string("m ") + per).c_str(), rpe.translation_m);
    PrintStats("RPE rotation", (std::string("deg ") + per).c_str(), rpe.rotation_deg);
    json["delta"] = args.delta;
    json["delta_unit"] = args.delta_unit;
    json["translation_m"] = StatsJson(rpe.translation_m);
    json["rotation_deg"] = StatsJson(rpe.rotation_deg);
    Json pairs = Json::array();
    for (const auto& p : rpe.pairs) {
      pairs.push_back({{"timestamp_s", p.timestamp_s}, {"interval_s", p.interval_s},
                       {"translation_m", p.translation_m}, {"rotation_deg", p.rotation_deg}});
      times.push_back(p.timestamp_s);
      errors.push_back(p.translation_m);
    }
    json["pairs"] = pairs;
    json["distinct_ground_truth_poses"] = rpe.distinct_ground_truth_poses;
    for (const StampedPose& p : gt) plot_gt.push_back(p.T_world_camera.translation());
    for (const StampedPose& p : est) plot_est.push_back(p.T_world_camera.translation());
    rmse = rpe.translation_m.rmse;
  }
  if (!args.json_path.empty()) WriteJsonFile(args.json_path, json);
  if (!args.plot_path.empty()) {
    WriteRgbPng(args.plot_path, PlotTrajectoryEvaluation(plot_gt, plot_est, times, errors, rmse));
    std::fprintf(stderr, "wrote %s (left: top view, ground truth green, estimate red; right: %s error over time)\n",
                 args.plot_path.c_str(), args.metric == "ate" ? "ATE" : "RPE translation");
  }
  outputs.Commit();
  return 0;
}

}  // namespace tools
}  // namespace vkslam
