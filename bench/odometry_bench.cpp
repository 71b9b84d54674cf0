// vkslam-bench section: RGB-D odometry over a TUM folder against its ground truth, vkslam per
// backend and Open3D (bench.h).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "bench.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/evaluation/trajectory_evaluation.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/kernels/core/camera.h"

namespace vkslam {
namespace bench {
namespace {

// Median of the first n values (all of them when there are fewer); NaN when there are none.
double MedianOfFirst(const std::vector<double>& values, size_t n) {
  n = std::min(n, values.size());
  if (n == 0) return NAN;
  return Summarize(std::vector<double>(values.begin(), values.begin() + long(n))).median;
}

std::string FormatOrDash(const char* format, double value) {
  return std::isfinite(value) ? Format(format, value) : "-";
}

json OdometryOptionsJson(const RgbdOdometryOptions& o) {
  auto weighting = [](const RobustWeighting& w) -> json {
    return {{"loss", EnumName(w.loss)},
            {"sigma", w.sigma},
            {"huber_k", w.huber_k},
            {"student_t_dof", w.student_t_dof},
            {"estimate_scale", w.estimate_scale}};
  };
  const RgbdAlignmentOptions& a = o.alignment;
  return {{"terms", EnumName(a.terms)},
          {"levels", o.frame.levels},
          {"depth_scale", o.frame.depth_scale},
          {"min_depth_m", o.frame.min_depth_m},
          {"max_depth_m", o.frame.max_depth_m},
          {"max_depth_jump_ratio", o.frame.max_depth_jump_ratio},
          {"bilateral", o.frame.bilateral.enabled},
          {"photometric", weighting(a.photometric)},
          {"geometric", weighting(a.geometric)},
          {"max_distance_m", a.max_distance_m},
          {"max_normal_angle_deg", a.max_normal_angle_deg},
          {"geometric_weight", a.geometric_weight},
          {"solver_max_iterations", o.solver.max_iterations},
          {"solver_function_tolerance", o.solver.function_tolerance},
          {"solver_min_inliers", o.solver.min_inliers},
          {"solver_min_inlier_ratio", o.solver.min_inlier_ratio},
          {"solver_max_translation_m", o.solver.max_translation_m},
          {"solver_max_rotation_deg", o.solver.max_rotation_deg},
          {"constant_velocity", o.constant_velocity},
          {"keyframe_max_translation_m", o.keyframe_max_translation_m},
          {"keyframe_max_rotation_deg", o.keyframe_max_rotation_deg},
          {"keyframe_min_inlier_ratio", o.keyframe_min_inlier_ratio},
          {"max_photometric_sigma", o.max_photometric_sigma},
          {"min_geometric_inlier_ratio", o.min_geometric_inlier_ratio}};
}

struct OdometryScore {
  bool scored = false;
  std::string note;  // why the row is not scored
  double ate_rmse_m = NAN;
  size_t ate_poses = 0;
  double rpe_translation_m_per_s = NAN;
  double rpe_rotation_deg_per_s = NAN;
  size_t rpe_pairs = 0;
};

// ATE and RPE over 1 s against the folder's ground truth, interpolated at the estimate's
// (colour) timestamps; only for a row that ran the whole sequence, so that every scored row
// covers the same motion.
OdometryScore ScoreOdometry(const OdometryData& data, const OdometryRow& row) {
  OdometryScore score;
  if (!data.ground_truth_error.empty()) {
    score.note = data.ground_truth_error;
    return score;
  }
  if (size_t(row.frames) < data.folder_frames) {
    score.note = Format("ran %d of the folder's %zu frames; only whole-sequence rows are scored",
                        row.frames, data.folder_frames);
    return score;
  }
  TrajectoryEvaluationOptions eval;
  eval.match = GroundTruthMatch::kInterpolated;
  try {
    const AbsoluteTrajectoryError ate = ComputeAte(data.ground_truth, row.trajectory, eval);
    const RelativePoseError rpe = ComputeRpe(data.ground_truth, row.trajectory,
                                             kOdometryRpeDeltaS, DeltaUnit::kSeconds, eval);
    score.ate_rmse_m = ate.translation_m.rmse;
    score.ate_poses = ate.translation_m.count;
    score.rpe_translation_m_per_s = rpe.translation_m.rmse / kOdometryRpeDeltaS;
    score.rpe_rotation_deg_per_s = rpe.rotation_deg.rmse / kOdometryRpeDeltaS;
    score.rpe_pairs = rpe.translation_m.count;
    score.scored = true;
  } catch (const std::exception& e) {
    score.note = e.what();
  }
  return score;
}

}  // namespace

void Bench::MeasureOdometry() {
  if (!options_.odometry) {
    Skip("odometry", "--no-odometry");
    return;
  }
  namespace fs = std::filesystem;
  OdometryData data;
  data.folder = options_.odometry_folder;
  if (!fs::is_directory(data.folder)) {
    Skip("odometry", "folder '" + data.folder + "' not found (--odometry-folder)");
    return;
  }
  // The vulkan rows may be asked for more frames than the others; decode what the longer needs.
  const int asked = std::max(options_.odometry_frames, options_.odometry_vulkan_frames);
  try {
    const std::string associations = data.folder + "/associations.txt";
    // Without an associations file the lists are paired as the TUM tools do.
    const std::vector<TumFrame> all =
        ReadTumRgbdFolder(data.folder, fs::exists(associations) ? associations : "");
    if (all.size() < 2) {
      throw std::runtime_error(Format("%zu associated frames, at least 2 needed", all.size()));
    }
    data.folder_frames = all.size();
    data.frames.assign(all.begin(), all.begin() + long(std::min(all.size(), size_t(asked))));
    const auto start = std::chrono::steady_clock::now();
    for (const TumFrame& f : data.frames) {
      data.rgb.push_back(ReadRgbPng(f.rgb_path));
      data.depth.push_back(ReadDepthPng(f.depth_path));
    }
    data.decode_ms = std::chrono::duration<double, std::milli>(
                         std::chrono::steady_clock::now() - start).count();
  } catch (const std::exception& e) {
    Skip("odometry", "reading '" + data.folder + "': " + e.what());
    return;
  }
  try {
    data.ground_truth = ReadTumTrajectory(data.folder + "/groundtruth.txt");
  } catch (const std::exception& e) {
    data.ground_truth_error = std::string("no ground truth: ") + e.what();
  }
  const int decoded = int(data.frames.size());
  const int frames = std::min(options_.odometry_frames, decoded);
  const int vulkan_frames =
      std::min(decoded, options_.odometry_vulkan_frames > 0
                            ? options_.odometry_vulkan_frames
                            : std::min(options_.odometry_frames, kOdometryVulkanDefaultFrames));
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  std::printf("\n== RGB-D odometry on %s: %d of %zu frames, %dx%d, decoded in %.0f ms before "
              "any timing; TUM fr1 intrinsics %.1f %.1f %.1f %.1f, depth scale %.0f\n",
              data.folder.c_str(), decoded, data.folder_frames, data.rgb[0].width,
              data.rgb[0].height, data.decode_ms, k.fx, k.fy, k.cx, k.cy, kTumDepthScale);
  std::printf("(each vkslam row: one untimed warm-up pass (cpu: all its frames; vulkan: the first "
              "%d), then one timed pass from frame 0; cpu and Open3D rows %d frames%s; ground "
              "truth interpolated at the colour timestamps)\n",
              kOdometryVulkanWarmupFrames, frames,
              options_.run_vulkan ? Format(", vulkan rows %d", vulkan_frames).c_str() : "");
  odometry_ = {{"folder", data.folder},
               {"folder_frames", data.folder_frames},
               {"decoded_frames", decoded},
               {"decode_ms", data.decode_ms},
               {"width", data.rgb[0].width},
               {"height", data.rgb[0].height},
               {"intrinsics", {k.fx, k.fy, k.cx, k.cy}},
               {"depth_scale", kTumDepthScale},
               {"frames", frames},
               {"vulkan_frames", vulkan_frames},
               {"vulkan_warmup_frames", kOdometryVulkanWarmupFrames},
               {"timed", "vkslam: OdometryFrameResult::frame_ms (RgbdFrame: upload, pyramid, "
                         "gradients, normals) and solve_ms (every evaluation + Ceres), per frame "
                         "1..frames-1, total = their sum; Open3D: per pair, RGBDImage creation "
                         "of the new frame + ComputeRGBDOdometry. PNG decoding untimed."},
               {"accuracy", "ground truth interpolated at the colour timestamps "
                            "(GroundTruthMatch::kInterpolated, max gap 0.02 s); ATE RMSE after "
                            "rigid alignment; RPE RMSE over 1 s (DeltaUnit::kSeconds); only rows "
                            "that ran every frame of the folder"}};
  if (!data.ground_truth_error.empty()) Skip("odometry accuracy", data.ground_truth_error);

  if (options_.run_cpu) {
    MeasureVkslamOdometry({"vkslam-cpu", Backend::kCpu, options_.cpu_threads},
                          {AlignmentTerms::kPhotometric, AlignmentTerms::kHybrid}, frames, data);
    // Open3D's figure in the issue is single-threaded.
    MeasureVkslamOdometry({"vkslam-cpu-1t", Backend::kCpu, 1}, {AlignmentTerms::kHybrid}, frames,
                          data);
  }
  if (options_.run_vulkan) {
    MeasureVkslamOdometry({"vkslam-vulkan", Backend::kVulkan, 0},
                          {AlignmentTerms::kPhotometric, AlignmentTerms::kHybrid}, vulkan_frames,
                          data);
  }
  MeasurePeerOdometry(data);
  ReportOdometry(data);
}

void Bench::MeasureVkslamOdometry(const ImplSpec& spec, const std::vector<AlignmentTerms>& modes,
                                  int frames, const OdometryData& data) {
  const std::unique_ptr<Context> context = SectionContext(spec, "odometry");
  if (!context) return;
  const bool is_vulkan = spec.backend == Backend::kVulkan;
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  for (AlignmentTerms terms : modes) {
    RgbdOdometryOptions options;
    options.alignment.terms = terms;
    options.frame.depth_scale = kTumDepthScale;
    OdometryRow row;
    row.impl = spec.impl;
    row.mode = EnumName(terms);
    row.device = context->device_name();
    row.threads = is_vulkan ? LavapipeThreads(context->device_name()) : context->cpu_threads();
    row.frames = frames;
    row.warmup_frames = is_vulkan ? std::min(frames, kOdometryVulkanWarmupFrames) : frames;
    row.keyframes = 0;
    json per_frame = json::array();
    try {
      {
        // Its own tracker, so that the timed pass starts from frame 0 as a fresh run does.
        RgbdOdometry warmup(*context, k, options);
        for (int i = 0; i < row.warmup_frames; ++i) {
          warmup.Track(data.rgb[size_t(i)], data.depth[size_t(i)],
                       data.frames[size_t(i)].rgb_timestamp_s);
        }
      }
      RgbdOdometry odometry(*context, k, options);
      for (int i = 0; i < frames; ++i) {
        const OdometryFrameResult r = odometry.Track(data.rgb[size_t(i)], data.depth[size_t(i)],
                                                     data.frames[size_t(i)].rgb_timestamp_s);
        row.keyframes += r.new_keyframe ? 1 : 0;
        if (r.first) continue;
        row.frame_ms.push_back(r.frame_ms);
        row.solve_ms.push_back(r.solve_ms);
        row.total_ms.push_back(r.frame_ms + r.solve_ms);
        row.evaluations.push_back(r.solve.evaluations);
        row.refused += r.tracked ? 0 : 1;
        per_frame.push_back({{"frame", i},
                             {"timestamp_s", r.timestamp_s},
                             {"tracked", r.tracked},
                             {"failure", EnumName(r.solve.failure)},
                             {"new_keyframe", r.new_keyframe},
                             {"iterations", r.solve.iterations},
                             {"evaluations", r.solve.evaluations},
                             {"inlier_ratio", r.solve.inlier_ratio},
                             {"photometric_sigma", r.photometric_sigma},
                             {"geometric_inlier_ratio", r.geometric_inlier_ratio},
                             {"frame_ms", r.frame_ms},
                             {"solve_ms", r.solve_ms}});
        if (!r.tracked) per_frame.back()["message"] = r.solve.message;
      }
      row.trajectory = odometry.trajectory();
    } catch (const Error& e) {
      Skip(spec.impl + " odometry " + row.mode,
           std::string(CategoryName(e.category())) + ": " + e.what());
      continue;
    } catch (const std::exception& e) {
      Skip(spec.impl + " odometry " + row.mode, e.what());
      continue;
    }
    row.settings = OdometryOptionsJson(options);
    row.settings["per_frame"] = per_frame;
    const double total = MedianOfFirst(row.total_ms, row.total_ms.size());
    std::printf("  %-14s %-12s %3d frames (warm-up %d): median frame %.2f + solve %.2f ms, "
                "total %.2f ms (%.1f Hz), %.0f evaluations, refused %d, keyframes %d\n",
                row.impl.c_str(), row.mode.c_str(), row.frames, row.warmup_frames,
                MedianOfFirst(row.frame_ms, row.frame_ms.size()),
                MedianOfFirst(row.solve_ms, row.solve_ms.size()), total, 1000.0 / total,
                MedianOfFirst(row.evaluations, row.evaluations.size()), row.refused,
                row.keyframes);
    odometry_rows_.push_back(std::move(row));
  }
}

void Bench::MeasurePeerOdometry(const OdometryData& data) {
#ifdef VKSLAM_BENCH_HAVE_PEERS
  if (!options_.peers) {
    Skip("odometry peers", "--no-peers");
    return;
  }
  const int frames = std::min(options_.odometry_frames, int(data.frames.size()));
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  std::vector<PeerRgbdFrame> peer_frames;
  for (int i = 0; i < frames; ++i) {
    PeerRgbdFrame p;
    p.width = data.rgb[size_t(i)].width;
    p.height = data.rgb[size_t(i)].height;
    p.rgb = reinterpret_cast<const uint8_t*>(data.rgb[size_t(i)].data.data());
    p.depth = data.depth[size_t(i)].data.data();
    p.depth_scale = kTumDepthScale;
    p.fx = k.fx, p.fy = k.fy, p.cx = k.cx, p.cy = k.cy;
    p.timestamp_s = data.frames[size_t(i)].rgb_timestamp_s;  // as ours: the colour time
    peer_frames.push_back(p);
  }
  for (Open3dOdometryTerm term : {Open3dOdometryTerm::kColor, Open3dOdometryTerm::kHybrid}) {
    const std::string mode = term == Open3dOdometryTerm::kColor ? "color" : "hybrid";
    Open3dOdometryOptions options;
    options.term = term;
    OdometrySequenceResult result;
    try {
      result = RunOpen3dRgbdOdometrySequence(peer_frames, options);
    } catch (const std::exception& e) {
      Skip("open3d odometry " + mode, e.what());
      continue;
    }
    OdometryRow row;
    row.impl = "open3d";
    row.mode = mode;
    row.device = "cpu (" + cpu_model_ + ")";
    row.threads = result.threads;
    row.frames = frames;
    row.total_ms = result.wall_ms;
    row.refused = result.failures;
    for (size_t i = 0; i < result.T_world_camera.size(); ++i) {
      row.trajectory.push_back({result.timestamps_s[i], FromPeer(result.T_world_camera[i])});
    }
    row.settings["version"] = result.version;
    for (const auto& kv : result.settings) row.settings[kv.first] = kv.second;
    row.settings["first_frame_ms"] = result.first_frame_ms;
    row.settings["success"] = result.success;
    const double total = MedianOfFirst(row.total_ms, row.total_ms.size());
    std::printf("  %-14s %-12s %3d frames (no warm-up): median per pair %.2f ms (%.1f Hz), "
                "%d threads, %d pairs failed; %s\n",
                row.impl.c_str(), mode.c_str(), frames, total, 1000.0 / total, result.threads,
                result.failures, result.version.c_str());
    odometry_rows_.push_back(std::move(row));
  }
#else
  (void)data;
  Skip("odometry peers", "built with VKSLAM_BENCH_PEERS=OFF");
#endif
}

void Bench::ReportOdometry(const OdometryData& data) {
  std::printf("\n== RGB-D odometry results (ms per frame, medians over frames 1..n-1; total = "
              "frame + solve of one frame, Open3D: one pair; Hz = 1000 / median total; accuracy "
              "vs groundtruth.txt interpolated at the colour timestamps: ATE RMSE, RPE RMSE over "
              "%.0f s; only rows that ran all %zu frames)\n",
              kOdometryRpeDeltaS, data.folder_frames);
  std::printf("%-14s %-12s %4s %6s %5s %9s %9s %9s %7s %6s %7s %4s %8s %8s %9s\n", "impl", "mode",
              "thr", "frames", "warm", "frame_ms", "solve_ms", "total_ms", "Hz", "evals",
              "refused", "kf", "ATE_m", "RPE_m/s", "RPE_deg/s");
  json rows = json::array();
  for (const OdometryRow& row : odometry_rows_) {
    const size_t n = row.total_ms.size();
    const double frame = MedianOfFirst(row.frame_ms, n);
    const double solve = MedianOfFirst(row.solve_ms, n);
    const double total = MedianOfFirst(row.total_ms, n);
    const double evaluations = MedianOfFirst(row.evaluations, n);
    const OdometryScore score = ScoreOdometry(data, row);
    std::printf("%-14s %-12s %4d %6d %5d %9s %9s %9.2f %7.1f %6s %7d %4s %8s %8s %9s\n",
                row.impl.c_str(), row.mode.c_str(), row.threads, row.frames, row.warmup_frames,
                FormatOrDash("%.2f", frame).c_str(), FormatOrDash("%.2f", solve).c_str(), total,
                1000.0 / total, FormatOrDash("%.0f", evaluations).c_str(), row.refused,
                row.keyframes < 0 ? "-" : Format("%d", row.keyframes).c_str(),
                FormatOrDash("%.4f", score.ate_rmse_m).c_str(),
                FormatOrDash("%.4f", score.rpe_translation_m_per_s).c_str(),
                FormatOrDash("%.3f", score.rpe_rotation_deg_per_s).c_str());
    double evaluations_mean = 0.0;
    for (double e : row.evaluations) evaluations_mean += e / double(row.evaluations.size());
    json accuracy = {{"scored", score.scored}};
    if (score.scored) {
      accuracy["ate_rmse_m"] = score.ate_rmse_m;
      accuracy["ate_poses"] = score.ate_poses;
      accuracy["rpe_delta_s"] = kOdometryRpeDeltaS;
      accuracy["rpe_translation_rmse_m_per_s"] = score.rpe_translation_m_per_s;
      accuracy["rpe_rotation_rmse_deg_per_s"] = score.rpe_rotation_deg_per_s;
      accuracy["rpe_pairs"] = score.rpe_pairs;
    } else {
      accuracy["note"] = score.note;
    }
    json entry = {{"impl", row.impl},
                  {"mode", row.mode},
                  {"device", row.device},
                  {"threads", row.threads},
                  {"frames", row.frames},
                  {"warmup_frames", row.warmup_frames},
                  {"timed_frames", n},
                  {"median_total_ms", total},
                  {"hz", 1000.0 / total},
                  {"refused", row.refused},
                  {"total_ms", row.total_ms},
                  {"accuracy", accuracy},
                  {"settings", row.settings}};
    if (!row.frame_ms.empty()) {
      entry["median_frame_ms"] = frame;
      entry["median_solve_ms"] = solve;
      entry["median_evaluations"] = evaluations;
      entry["mean_evaluations"] = evaluations_mean;
      entry["keyframes"] = row.keyframes;
      entry["frame_ms"] = row.frame_ms;
      entry["solve_ms"] = row.solve_ms;
    }
    rows.push_back(entry);
  }
  odometry_["rows"] = rows;

  auto find = [&](const std::string& impl, const std::string& mode) -> const OdometryRow* {
    for (const OdometryRow& r : odometry_rows_) {
      if (r.impl == impl && r.mode == mode) return &r;
    }
    return nullptr;
  };
  // Both medians over the frames both rows ran (the vulkan rows run fewer), so a ratio compares
  // the same motion.
  json ratios = json::array();
  bool header = false;
  auto ratio = [&](const OdometryRow* ours, const OdometryRow* other) {
    if (ours == nullptr || other == nullptr) return;
    const int common = std::min(ours->frames, other->frames);
    const double ours_ms = MedianOfFirst(ours->total_ms, size_t(common - 1));
    const double other_ms = MedianOfFirst(other->total_ms, size_t(common - 1));
    if (!header) {
      std::printf("\nratios, per-frame median total, both over the frames both rows ran (< 1: "
                  "the first faster)\n");
      header = true;
    }
    const std::string a = Format("%s %s (%d)", ours->impl.c_str(), ours->mode.c_str(),
                                 ours->threads);
    const std::string b = Format("%s %s (%d)", other->impl.c_str(), other->mode.c_str(),
                                 other->threads);
    std::printf("ratio %-32s / %-28s = %8.3f  (%.2f / %.2f ms, frames 1..%d)\n", a.c_str(),
                b.c_str(), ours_ms / other_ms, ours_ms, other_ms, common - 1);
    ratios.push_back({{"ours_impl", ours->impl},
                      {"ours_mode", ours->mode},
                      {"ours_threads", ours->threads},
                      {"ours_median_total_ms", ours_ms},
                      {"other_impl", other->impl},
                      {"other_mode", other->mode},
                      {"other_threads", other->threads},
                      {"other_median_total_ms", other_ms},
                      {"frames", common},
                      {"ratio", ours_ms / other_ms}});
  };
  for (const std::string ours : {"vkslam-cpu", "vkslam-cpu-1t", "vkslam-vulkan"}) {
    ratio(find(ours, "hybrid"), find("open3d", "hybrid"));
  }
  for (const std::string ours : {"vkslam-cpu", "vkslam-vulkan"}) {
    ratio(find(ours, "photometric"), find("open3d", "color"));
  }
  for (const std::string mode : {"photometric", "hybrid"}) {
    ratio(find("vkslam-vulkan", mode), find("vkslam-cpu", mode));
  }
  odometry_["ratios"] = ratios;
}
}  // namespace bench
}  // namespace vkslam
