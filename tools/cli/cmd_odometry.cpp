// `vkslam odometry <tum-folder> --out traj.txt`: dense RGB-D odometry (host/odometry/rgbd_odometry.h)
// over a TUM RGB-D folder, the trajectory written in the TUM format, progress on stderr and a
// summary at the end (with ATE / RPE when the folder has a groundtruth.txt).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_checks.h"
#include "commands.h"
#include "json_file.h"
#include "trajectory_report.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/evaluation/trajectory_evaluation.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/io/tum_dataset.h"
#include "vkslam/host/odometry/rgbd_odometry.h"
#include "vkslam/kernels/core/rigid_transform.h"

namespace vkslam {
namespace tools {
namespace {

using Json = nlohmann::ordered_json;

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

double SecondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

}  // namespace

int RunOdometryCommand(const OdometryArgs& args) {
  RequireFlag(args.max_frames >= 0, "--max-frames", args.max_frames, "must be >= 0 (0: all)");
  RequireFlag(std::isfinite(args.depth_scale) && args.depth_scale > 0.f, "--depth-scale",
              args.depth_scale, "must be finite and > 0 (depth units per metre)");
  RequireFlag(args.levels >= 1 && args.levels <= 12, "--levels", args.levels,
              "must be in [1, 12]");
  const PinholeIntrinsics k = ParseIntrinsicsFlag(args.intrinsics, TumFreiburg1Intrinsics());
  const std::vector<TumFrame> frames = ReadTumRgbdFolder(args.folder, args.associations_path);
  if (frames.empty()) {
    throw Error(Error::Category::kInvalidArgument, "no associated frames in '" + args.folder + "'");
  }
  const size_t count = args.max_frames > 0 ? std::min(frames.size(), size_t(args.max_frames))
                                           : frames.size();
  const std::string gt_path = args.folder + "/groundtruth.txt";
  OutputFiles outputs(TumFolderInputs(args.folder, args.associations_path, frames));
  outputs.Add(args.out_path, "--out");
  outputs.Add(args.json_path, "--json");
  // The optional ground truth is read before the run: a bad one is a warning, not a failure.
  const Trajectory gt = ReadOptionalGroundTruth(gt_path, "vkslam odometry");
  Context context(ParseEnum<Backend>(args.backend));
  RgbdOdometryOptions options;
  options.alignment.terms = ParseEnum<AlignmentTerms>(args.mode);
  options.frame.depth_scale = args.depth_scale;
  options.frame.levels = args.levels;
  options.frame.bilateral.enabled = args.bilateral;
  RgbdOdometry odometry(context, k, options);
  std::fprintf(stderr, "vkslam odometry: %zu frames of %s, %s terms, on %s\n", count,
               args.folder.c_str(), args.mode.c_str(), context.device_name().c_str());

  const bool tty = isatty(fileno(stderr)) != 0;
  std::vector<double> decode_ms, frame_ms, solve_ms, total_ms;
  int failures = 0, keyframes = 0;
  Json per_frame = Json::array();
  const auto start = std::chrono::steady_clock::now();
  for (size_t i = 0; i < count; ++i) {
    const auto frame_start = std::chrono::steady_clock::now();
    double decoded = 0.0;
    OdometryFrameResult r;
    try {
      const RgbImage rgb = ReadRgbPng(frames[i].rgb_path);
      const DepthImageU16 depth = ReadDepthPng(frames[i].depth_path);
      decoded = SecondsSince(frame_start) * 1e3;
      r = odometry.Track(rgb, depth, frames[i].rgb_timestamp_s);
    } catch (const Error& e) {
      throw Error(e.category(), "frame " + std::to_string(i) + " (colour '" +
                                    frames[i].rgb_path + "', depth '" + frames[i].depth_path +
                                    "', t = " + std::to_string(frames[i].rgb_timestamp_s) +
                                    "): " + e.what());
    }
    decode_ms.push_back(decoded);
    frame_ms.push_back(r.frame_ms);
    solve_ms.push_back(r.solve_ms);
    total_ms.push_back(SecondsSince(frame_start) * 1e3);
    failures += r.tracked ? 0 : 1;
    keyframes += r.new_keyframe ? 1 : 0;
    if (!r.first) {
      per_frame.push_back({{"timestamp_s", r.timestamp_s},
                           {"tracked", r.tracked},
                           {"failure", EnumName(r.solve.failure)},
                           {"new_keyframe", r.new_keyframe},
                           {"iterations", r.solve.iterations},
                           {"evaluations", r.solve.evaluations},
                           {"inlier_ratio", r.solve.inlier_ratio},
                           {"final_cost", r.solve.final_cost},
                           {"frame_ms", r.frame_ms},
                           {"solve_ms", r.solve_ms}});
      if (!r.tracked) {
        std::fprintf(stderr, "%sframe %zu (t = %.6f): update refused (%s): %s\n", tty ? "\n" : "",
                     i, r.timestamp_s, EnumName(r.solve.failure), r.solve.message.c_str());
      }
    }
    const double elapsed = SecondsSince(start);
    const double hz = double(i + 1) / elapsed;
    const double eta = double(count - i - 1) / hz;
    if (tty || (i + 1) % 20 == 0 || i + 1 == count) {
      std::fprintf(stderr, "%s[%4zu/%zu] %5.1f%%  %6.1f Hz  ETA %6.1f s  keyframes %d  refused %d%s",
                   tty ? "\r" : "", i + 1, count, 100.0 * double(i + 1) / double(count), hz, eta,
                   keyframes, failures, tty ? "" : "\n");
    }
  }
  if (tty) std::fprintf(stderr, "\n");
  const double elapsed = SecondsSince(start);
  WriteTumTrajectory(args.out_path, odometry.trajectory());
  std::printf("frames %zu  tracked %zu  refused %d  keyframes %d  wall %.2f s (%.1f Hz incl. PNG decoding)\n",
              count, count - size_t(failures), failures, keyframes, elapsed, double(count) / elapsed);
  std::printf("median per frame: decode %.2f ms  frame %.2f ms  solve %.2f ms  total %.2f ms\n",
              Median(decode_ms), Median(frame_ms), Median(solve_ms), Median(total_ms));
  std::printf("wrote %s\n", args.out_path.c_str());
  Json summary{{"folder", args.folder}, {"mode", args.mode}, {"device", context.device_name()},
               {"frames", count}, {"refused", failures}, {"keyframes", keyframes},
               {"median_ms", {{"decode", Median(decode_ms)}, {"frame", Median(frame_ms)},
                              {"solve", Median(solve_ms)}, {"total", Median(total_ms)}}}};
  if (!gt.empty() && count > 1) {
    std::printf("against %s (interpolated at the colour timestamps):", gt_path.c_str());
    PrintTrajectoryErrors(gt, odometry.trajectory(), &summary);
    std::printf("\n");
  }
  if (!args.json_path.empty()) {
    summary["per_frame"] = per_frame;
    WriteJsonFile(args.json_path, summary);
  }
  outputs.Commit();
  return 0;
}

}  // namespace tools
}  // namespace vkslam
