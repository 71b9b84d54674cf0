// `vkslam slam <tum-folder> --out traj.txt`: RGB-D SLAM (host/slam/rgbd_slam.h) over a TUM RGB-D
// folder: every frame's corrected pose in the TUM format, optionally the keyframe graph as g2o,
// progress on stderr and a summary with ATE / RPE before and after loop closure when the
// folder has a groundtruth.txt.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_checks.h"
#include "commands.h"
#include "json_file.h"
#include "trajectory_report.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/graph/g2o_file.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/io/tum_dataset.h"
#include "vkslam/host/slam/rgbd_slam.h"
#include "vkslam/kernels/core/rigid_transform.h"

namespace vkslam {
namespace tools {
namespace {

using Json = nlohmann::ordered_json;

double SecondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// The loop's error against the ground truth (the relative pose of the two keyframes' frames),
// when both timestamps are covered.
bool LoopError(const Trajectory& gt, double t_candidate, double t_query,
               const Eigen::Isometry3d& T_candidate_query, PoseError* error) {
  Eigen::Isometry3d a, b;
  if (!InterpolatePose(gt, t_candidate, 0.02, &a) || !InterpolatePose(gt, t_query, 0.02, &b)) {
    return false;
  }
  *error = ComputePoseError(a.inverse() * b, T_candidate_query);
  return true;
}

}  // namespace

int RunSlamCommand(const SlamArgs& args) {
  RequireFlag(args.max_frames >= 0, "--max-frames", args.max_frames, "must be >= 0 (0: all)");
  RequireFlag(std::isfinite(args.depth_scale) && args.depth_scale > 0.f, "--depth-scale",
              args.depth_scale, "must be finite and > 0 (depth units per metre)");
  const PinholeIntrinsics k = ParseIntrinsicsFlag(args.intrinsics, TumFreiburg1Intrinsics());
  const std::vector<TumFrame> frames = ReadTumRgbdFolder(args.folder, args.associations_path);
  if (frames.empty()) {
    throw Error(Error::Category::kInvalidArgument, "no associated frames in '" + args.folder + "'");
  }
  const size_t count =
      args.max_frames > 0 ? std::min(frames.size(), size_t(args.max_frames)) : frames.size();
  const std::string gt_path = args.folder + "/groundtruth.txt";
  OutputFiles outputs(TumFolderInputs(args.folder, args.associations_path, frames));
  outputs.Add(args.out_path, "--out");
  outputs.Add(args.graph_path, "--graph");
  outputs.Add(args.odometry_path, "--odometry-out");
  outputs.Add(args.json_path, "--json");
  const Trajectory gt = ReadOptionalGroundTruth(gt_path, "vkslam slam");
  Context context(ParseEnum<Backend>(args.backend));
  RgbdSlamOptions options;
  options.odometry.alignment.terms = ParseEnum<AlignmentTerms>(args.mode);
  options.odometry.frame.depth_scale = args.depth_scale;
  options.loop_closure = !args.no_loop_closure;
  options.background = !args.foreground;
  RgbdSlam slam(context, k, options);
  std::fprintf(stderr, "vkslam slam: %zu frames of %s, %s terms, on %s%s\n", count,
               args.folder.c_str(), args.mode.c_str(), context.device_name().c_str(),
               options.loop_closure ? "" : " (loop closure off)");

  const bool tty = isatty(fileno(stderr)) != 0;
  int refused = 0;
  Json keyframe_timestamps = Json::array();
  const auto start = std::chrono::steady_clock::now();
  for (size_t i = 0; i < count; ++i) {
    SlamFrameResult r;
    try {
      const RgbImage rgb = ReadRgbPng(frames[i].rgb_path);
      const DepthImageU16 depth = ReadDepthPng(frames[i].depth_path);
      r = slam.Track(rgb, depth, frames[i].rgb_timestamp_s);
    } catch (const Error& e) {
      throw Error(e.category(), "frame " + std::to_string(i) + " (colour '" + frames[i].rgb_path +
                                    "', depth '" + frames[i].depth_path + "', t = " +
                                    std::to_string(frames[i].rgb_timestamp_s) + "): " + e.what());
    }
    refused += r.odometry.tracked ? 0 : 1;
    if (r.odometry.new_keyframe) keyframe_timestamps.push_back(frames[i].rgb_timestamp_s);
    const double elapsed = SecondsSince(start);
    const double hz = double(i + 1) / elapsed;
    if (tty || (i + 1) % 20 == 0 || i + 1 == count) {
      const SlamStats s = slam.stats();
      std::fprintf(stderr,
                   "%s[%4zu/%zu] %5.1f%%  %6.1f Hz  ETA %6.1f s  keyframes %d  loops tried %d "
                   "accepted %d  refused %d%s",
                   tty ? "\r" : "", i + 1, count, 100.0 * double(i + 1) / double(count), hz,
                   double(count - i - 1) / hz, r.keyframe_id + 1, s.candidates, s.accepted, refused,
                   tty ? "" : "\n");
    }
  }
  const double tracked_s = SecondsSince(start);
  slam.Finish();
  if (tty) std::fprintf(stderr, "\n");
  const double elapsed = SecondsSince(start);
  const Trajectory trajectory = slam.trajectory();
  const SlamStats stats = slam.stats();
  WriteTumTrajectory(args.out_path, trajectory);
  if (!args.odometry_path.empty())
    WriteTumTrajectory(args.odometry_path, slam.odometry_trajectory());
  if (!args.graph_path.empty()) WriteG2o(slam.graph(), args.graph_path);

  std::printf(
      "frames %zu  keyframes %d  refused %d  loops tried %d  accepted %d  "
      "optimisations %d\n",
      count, stats.keyframes, refused, stats.candidates, stats.accepted, stats.optimisations);
  std::printf(
      "wall %.2f s (%.1f Hz incl. PNG decoding; tracking done at %.2f s); loop work %.2f s, "
      "graph optimisation %.2f s (worker%s)\n",
      elapsed, double(count) / elapsed, tracked_s, stats.loop_ms / 1e3, stats.optimise_ms / 1e3,
      options.background ? " thread" : " inline");
  Json summary{{"folder", args.folder},
               {"mode", args.mode},
               {"device", context.device_name()},
               {"frames", count},
               {"keyframes", stats.keyframes},
               {"refused", refused},
               {"loops_tried", stats.candidates},
               {"loops_accepted", stats.accepted},
               {"optimisations", stats.optimisations},
               {"wall_s", elapsed},
               {"tracking_s", tracked_s},
               {"loop_s", stats.loop_ms / 1e3},
               {"optimise_s", stats.optimise_ms / 1e3}};
  // Each verified loop; with ground truth, its error (a false loop: accepted and off by more than
  // 5 cm or 3 degrees).
  Json loops = Json::array();
  int false_loops = 0, judged = 0;
  for (const SlamLoop& l : slam.loops()) {
    Json entry{{"candidate", l.candidate_id},
               {"query", l.query_id},
               {"candidate_t", l.candidate_timestamp_s},
               {"query_t", l.query_timestamp_s},
               {"similarity", l.candidate.similarity},
               {"appearance_only", l.candidate.appearance_only},
               {"accepted", l.verification.accepted},
               {"reason", l.verification.reason},
               {"inlier_ratio", l.verification.inlier_ratio},
               {"photometric_sigma", l.verification.photometric_sigma},
               {"geometric_inlier_ratio", l.verification.geometric_inlier_ratio},
               {"information_ratio", l.verification.information_ratio},
               {"consistency_m", l.verification.consistency_m},
               {"consistency_deg", l.verification.consistency_deg},
               {"verify_ms", l.verify_ms}};
    PoseError error;
    if (l.verification.accepted && !gt.empty() &&
        LoopError(gt, l.candidate_timestamp_s, l.query_timestamp_s,
                  l.verification.T_candidate_query, &error)) {
      entry["error_m"] = error.translation_m;
      entry["error_deg"] = error.rotation_deg;
      ++judged;
      false_loops += error.translation_m > 0.05 || error.rotation_deg > 3.0 ? 1 : 0;
    }
    loops.push_back(entry);
  }
  if (judged > 0) {
    std::printf("accepted loops against the ground truth: %d judged, %d false (> 5 cm or 3 deg)\n",
                judged, false_loops);
    summary["false_loops"] = false_loops;
  }
  if (!gt.empty() && count > 1) {
    std::printf("odometry only   (interpolated at the colour timestamps):");
    Json before;
    PrintTrajectoryErrors(gt, slam.odometry_trajectory(), &before);
    std::printf("\nwith loop closure                                     :");
    Json after;
    PrintTrajectoryErrors(gt, trajectory, &after);
    std::printf("\n");
    summary["odometry_only"] = before;
    summary["slam"] = after;
  }
  std::printf("wrote %s\n", args.out_path.c_str());
  if (!args.json_path.empty()) {
    summary["loops"] = loops;
    summary["keyframe_timestamps"] = keyframe_timestamps;
    WriteJsonFile(args.json_path, summary);
  }
  outputs.Commit();
  return 0;
}

}  // namespace tools
}  // namespace vkslam
