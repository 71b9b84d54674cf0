// vkslam-bench section: RGB-D SLAM against the odometry alone (slam_bench.h).
#include "slam_bench.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "bench_common.h"
#include "vkslam/engine/context.h"
#include "vkslam/host/evaluation/trajectory_evaluation.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/io/tum_dataset.h"
#include "vkslam/host/slam/rgbd_slam.h"
#include "vkslam/kernels/core/rigid_transform.h"

namespace vkslam {
namespace bench {
namespace {

using json = nlohmann::json;

struct Folder {
  std::string name;
  std::vector<TumFrame> frames;
  std::vector<RgbImage> rgb;
  std::vector<DepthImageU16> depth;
  Trajectory ground_truth;
};

double Ms(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

struct Errors {
  double ate_m = 0, rpe_m_per_s = 0, rpe_deg_per_s = 0;
};

Errors Evaluate(const Trajectory& gt, const Trajectory& estimate) {
  TrajectoryEvaluationOptions eval;
  eval.match = GroundTruthMatch::kInterpolated;
  Errors e;
  e.ate_m = ComputeAte(gt, estimate, eval).translation_m.rmse;
  const RelativePoseError rpe = ComputeRpe(gt, estimate, 1.0, DeltaUnit::kSeconds, eval);
  e.rpe_m_per_s = rpe.translation_m.rmse;
  e.rpe_deg_per_s = rpe.rotation_deg.rmse;
  return e;
}

json ErrorsJson(const Errors& e) {
  return {{"ate_m", e.ate_m}, {"rpe_m_per_s", e.rpe_m_per_s}, {"rpe_deg_per_s", e.rpe_deg_per_s}};
}

}  // namespace

json RunSlamBench(const SlamBenchOptions& options) {
  json out = {{"false_loop_rule",
               "accepted, and its relative pose more than 5 cm or 3 deg from "
               "the ground truth's (interpolated at the colour timestamps)"},
              {"backend", "cpu"},
              {"rows", json::array()}};
  std::printf(
      "\n== RGB-D SLAM vs odometry alone (CPU backend, frames decoded beforehand; ms per frame: "
      "median over runs of total / frames)\n");
  std::printf("%-22s %6s %9s %9s %9s %9s %9s %7s  %5s %8s %6s  %-27s %-27s\n", "folder", "frames",
              "odo ms", "track ms", "slam ms", "loop ms", "optim ms", "ratio", "tried", "accepted",
              "false", "odometry ATE/RPE m/s/deg/s", "SLAM ATE/RPE");
  ContextOptions context_options;
  context_options.quiet = true;
  Context context(Backend::kCpu, context_options);
  const int runs = options.quick ? 1 : options.runs;
  for (const std::string& path : options.folders) {
    Folder f;
    f.name = std::filesystem::path(path).filename().string();
    try {
      const std::string associations = path + "/associations.txt";
      f.frames = ReadTumRgbdFolder(
          path, std::filesystem::exists(associations) ? associations : std::string());
      if (options.quick && f.frames.size() > 60) f.frames.resize(60);
      f.ground_truth = ReadTumTrajectory(path + "/groundtruth.txt");
      for (const TumFrame& frame : f.frames) {
        f.rgb.push_back(ReadRgbPng(frame.rgb_path));
        f.depth.push_back(ReadDepthPng(frame.depth_path));
      }
    } catch (const std::exception& e) {
      std::printf("SKIP slam %s: %s\n", path.c_str(), e.what());
      continue;
    }
    const double n = double(f.frames.size());
    std::vector<double> odometry_ms, track_ms, slam_ms, loop_ms, optimise_ms;
    Trajectory odometry_trajectory, slam_trajectory;
    std::vector<SlamLoop> loops;
    SlamStats stats;
    for (int run = 0; run < runs; ++run) {
      {
        RgbdOdometry odometry(context, TumFreiburg1Intrinsics());
        const auto start = std::chrono::steady_clock::now();
        for (size_t i = 0; i < f.frames.size(); ++i) {
          odometry.Track(f.rgb[i], f.depth[i], f.frames[i].rgb_timestamp_s);
        }
        odometry_ms.push_back(Ms(start) / n);
        odometry_trajectory = odometry.trajectory();
      }
      RgbdSlam slam(context, TumFreiburg1Intrinsics());
      const auto start = std::chrono::steady_clock::now();
      for (size_t i = 0; i < f.frames.size(); ++i) {
        slam.Track(f.rgb[i], f.depth[i], f.frames[i].rgb_timestamp_s);
      }
      track_ms.push_back(Ms(start) / n);
      slam.Finish();
      slam_ms.push_back(Ms(start) / n);
      stats = slam.stats();
      loop_ms.push_back(stats.loop_ms / n);
      optimise_ms.push_back(stats.optimise_ms / n);
      slam_trajectory = slam.trajectory();
      loops = slam.loops();
    }
    int false_loops = 0;
    json loop_rows = json::array();
    for (const SlamLoop& l : loops) {
      if (!l.verification.accepted) continue;
      Eigen::Isometry3d a, b;
      if (!InterpolatePose(f.ground_truth, l.candidate_timestamp_s, 0.02, &a) ||
          !InterpolatePose(f.ground_truth, l.query_timestamp_s, 0.02, &b)) {
        continue;
      }
      const PoseError e = ComputePoseError(a.inverse() * b, l.verification.T_candidate_query);
      false_loops += e.translation_m > 0.05 || e.rotation_deg > 3.0 ? 1 : 0;
      loop_rows.push_back({{"candidate_t", l.candidate_timestamp_s},
                           {"query_t", l.query_timestamp_s},
                           {"error_m", e.translation_m},
                           {"error_deg", e.rotation_deg}});
    }
    const Errors before = Evaluate(f.ground_truth, odometry_trajectory);
    const Errors after = Evaluate(f.ground_truth, slam_trajectory);
    const double odo = Summarize(odometry_ms).median, slam = Summarize(slam_ms).median;
    std::printf(
        "%-22s %6zu %9.2f %9.2f %9.2f %9.2f %9.2f %7.2f  %5d %8d %6d  %.4f/%.4f/%.3f     "
        "%.4f/%.4f/%.3f\n",
        f.name.c_str(), f.frames.size(), odo, Summarize(track_ms).median, slam,
        Summarize(loop_ms).median, Summarize(optimise_ms).median, slam / odo, stats.candidates,
        stats.accepted, false_loops, before.ate_m, before.rpe_m_per_s, before.rpe_deg_per_s,
        after.ate_m, after.rpe_m_per_s, after.rpe_deg_per_s);
    out["rows"].push_back({{"folder", f.name},
                           {"frames", f.frames.size()},
                           {"runs", runs},
                           {"keyframes", stats.keyframes},
                           {"odometry_ms_per_frame", odo},
                           {"slam_track_ms_per_frame", Summarize(track_ms).median},
                           {"slam_ms_per_frame", slam},
                           {"loop_ms_per_frame", Summarize(loop_ms).median},
                           {"optimise_ms_per_frame", Summarize(optimise_ms).median},
                           {"ratio_slam_over_odometry", slam / odo},
                           {"loops_tried", stats.candidates},
                           {"loops_accepted", stats.accepted},
                           {"false_loops", false_loops},
                           {"optimisations", stats.optimisations},
                           {"odometry_only", ErrorsJson(before)},
                           {"slam", ErrorsJson(after)},
                           {"accepted_loops", loop_rows}});
  }
  return out;
}

}  // namespace bench
}  // namespace vkslam
