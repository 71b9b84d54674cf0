// Ground truth and trajectory errors for the RGB-D commands (trajectory_report.h).
#include "trajectory_report.h"

#include <cstdio>
#include <fstream>

#include "cli_checks.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/evaluation/trajectory_evaluation.h"
#include "vkslam/kernels/core/rigid_transform.h"

namespace vkslam {
namespace tools {
namespace {

using Json = nlohmann::ordered_json;

bool FileExists(const std::string& path) { return std::ifstream(path).good(); }

// The reason in a library error, without the function name it starts with ("ComputeAte: ").
std::string Reason(const Error& e) {
  const std::string what = MessageOf(e);
  const size_t colon = what.find(": ");
  const bool prefixed = colon != std::string::npos && what.compare(0, 7, "Compute") == 0;
  return prefixed ? what.substr(colon + 2) : what;
}

// Runs `metric`; a metric the data cannot give (too few matched poses: kInvalidArgument from
// host/evaluation) is printed as "<name> unavailable (<reason>)" and is not an error.
template <typename Metric>
void TryMetric(const char* name, Json* summary, const Metric& metric) {
  try {
    metric();
  } catch (const Error& e) {
    if (e.category() != Error::Category::kInvalidArgument) throw;
    std::printf("  %s unavailable (%s)", name, Reason(e).c_str());
    (*summary)["unavailable"][name] = Reason(e);
  }
}

}  // namespace

Trajectory ReadOptionalGroundTruth(const std::string& path, const char* command) {
  Trajectory gt;
  if (!FileExists(path)) return gt;
  try {
    gt = ReadTumTrajectory(path);
    if (gt.empty())
      std::fprintf(stderr, "%s: warning: '%s' is empty (no poses)", command, path.c_str());
  } catch (const Error& e) {
    gt.clear();
    std::fprintf(stderr, "%s: warning: %s", command, MessageOf(e).c_str());
  }
  if (gt.empty()) std::fprintf(stderr, "; no evaluation against ground truth\n");
  return gt;
}

std::vector<std::string> TumFolderInputs(const std::string& folder,
                                         const std::string& associations_path,
                                         const std::vector<TumFrame>& frames) {
  std::vector<std::string> inputs = {folder + "/rgb.txt", folder + "/depth.txt", associations_path,
                                     folder + "/groundtruth.txt"};
  for (const TumFrame& f : frames) {
    inputs.push_back(f.rgb_path);
    inputs.push_back(f.depth_path);
  }
  return inputs;
}

void PrintTrajectoryErrors(const Trajectory& ground_truth, const Trajectory& estimate,
                           Json* summary) {
  TrajectoryEvaluationOptions eval;
  eval.match = GroundTruthMatch::kInterpolated;
  const Trajectory& est = estimate;
  const Trajectory& gt = ground_truth;
  TryMetric("ATE", summary, [&] {
    const AbsoluteTrajectoryError ate = ComputeAte(gt, est, eval);
    std::printf(" ATE rmse %.4f m", ate.translation_m.rmse);
    (*summary)["ate_rmse_m"] = ate.translation_m.rmse;
  });
  TryMetric("RPE over 1 s", summary, [&] {
    const RelativePoseError rpe = ComputeRpe(gt, est, 1.0, DeltaUnit::kSeconds, eval);
    std::printf("  RPE rmse %.4f m/s  %.3f deg/s", rpe.translation_m.rmse, rpe.rotation_deg.rmse);
    (*summary)["rpe_translation_m_per_s"] = rpe.translation_m.rmse;
    (*summary)["rpe_rotation_deg_per_s"] = rpe.rotation_deg.rmse;
  });
  if (est.size() >= 3) {
    TryMetric("RPE per frame", summary, [&] {
      const RelativePoseError per_frame_rpe = ComputeRpe(gt, est, 1.0, DeltaUnit::kFrames, eval);
      std::printf("  RPE per frame %.4f m  %.3f deg", per_frame_rpe.translation_m.rmse,
                  per_frame_rpe.rotation_deg.rmse);
      (*summary)["rpe_per_frame_m"] = per_frame_rpe.translation_m.rmse;
      (*summary)["rpe_per_frame_deg"] = per_frame_rpe.rotation_deg.rmse;
    });
  } else {  // one pair: the error of its relative motion (the TUM RPE leaves the last pose out)
    Eigen::Isometry3d gt0, gt1;
    if (InterpolatePose(gt, est[0].timestamp_s, 0.1, &gt0) &&
        InterpolatePose(gt, est[1].timestamp_s, 0.1, &gt1)) {
      const PoseError error = ComputePoseError(
          gt0.inverse() * gt1, est[0].T_world_camera.inverse() * est[1].T_world_camera);
      std::printf(" relative motion error %.4f m  %.3f deg", error.translation_m,
                  error.rotation_deg);
      (*summary)["pair_error_m"] = error.translation_m;
      (*summary)["pair_error_deg"] = error.rotation_deg;
    } else {
      std::printf(" no ground truth around the frames");
    }
  }
}

}  // namespace tools
}  // namespace vkslam
