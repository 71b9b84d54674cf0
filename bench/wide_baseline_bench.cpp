// vkslam-bench section: wide-baseline RGB-D pairs (wide_baseline_bench.h).
#include "wide_baseline_bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "bench_common.h"
#include "vkslam/engine/context.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/io/trajectory.h"
#include "vkslam/host/io/tum_dataset.h"
#include "vkslam/host/odometry/rgbd_odometry.h"
#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/core/rigid_transform.h"
#ifdef VKSLAM_BENCH_HAVE_PEERS
#include "peers/peers_odometry.h"
#endif

namespace vkslam {
namespace bench {
namespace {

using json = nlohmann::json;

constexpr double kSuccessTranslationM = 0.02;
constexpr double kSuccessRotationDeg = 1.0;
constexpr double kGroundTruthGapS = 0.02;  // largest gap InterpolatePose bridges
constexpr float kDepthScale = 5000.f;      // TUM

struct Pair {
  size_t reference = 0, current = 0;
  Eigen::Isometry3d T_current_reference_truth = Eigen::Isometry3d::Identity();
};

// One implementation's outcome on one pair.
struct Outcome {
  bool refused = false;  // the solver (or Open3D) reported failure
  PoseError error;
  double ms = 0.0;
  bool Recovered() const {
    return !refused && error.translation_m <= kSuccessTranslationM &&
           error.rotation_deg <= kSuccessRotationDeg;
  }
};

struct Folder {
  std::string path;
  std::vector<TumFrame> frames;
  Trajectory ground_truth;
  std::vector<RgbImage> rgb;
  std::vector<DepthImageU16> depth;
};

// The pairs (i, j) with t_j - t_i within 0.1 s of gap_s, first frames stride_s apart, both
// frames covered by the ground truth.
std::vector<Pair> PairsAt(const Folder& f, double gap_s, double stride_s, size_t max_pairs) {
  std::vector<Pair> pairs;
  double next_start = -INFINITY;
  for (size_t i = 0; i < f.frames.size() && pairs.size() < max_pairs; ++i) {
    const double ti = f.frames[i].rgb_timestamp_s;
    if (ti < next_start) continue;
    size_t best = f.frames.size();
    double best_dt = 0.1;
    for (size_t j = i + 1; j < f.frames.size(); ++j) {
      const double dt = std::abs(f.frames[j].rgb_timestamp_s - ti - gap_s);
      if (dt <= best_dt) best = j, best_dt = dt;
    }
    if (best == f.frames.size()) continue;
    Eigen::Isometry3d T_w_i, T_w_j;
    if (!InterpolatePose(f.ground_truth, ti, kGroundTruthGapS, &T_w_i) ||
        !InterpolatePose(f.ground_truth, f.frames[best].rgb_timestamp_s, kGroundTruthGapS,
                         &T_w_j)) {
      continue;
    }
    pairs.push_back({i, best, T_w_j.inverse() * T_w_i});
    next_start = ti + stride_s;
  }
  return pairs;
}

double Ms(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - since)
      .count();
}

// wide_preset false: the odometry's defaults (RgbdOdometryOptions, tuned for consecutive
// frames: four levels, few iterations, updates beyond 0.3 m / 30 deg refused); true: the
// library's presets for pairs far apart (WideBaselineFrameDefaults / WideBaselineSolverDefaults).
std::vector<Outcome> RunVkslam(Context& context, const Folder& f, const std::vector<Pair>& pairs,
                               AlignmentTerms terms, bool wide_preset) {
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  RgbdOdometryOptions o;
  o.frame.depth_scale = kDepthScale;
  o.alignment.terms = terms;
  if (wide_preset) {
    o.frame = WideBaselineFrameDefaults(f.rgb.front().width, f.rgb.front().height, o.frame);
    o.solver = WideBaselineSolverDefaults();
  }
  DenseRgbdAlignment alignment(context);
  std::vector<Outcome> out;
  for (const Pair& p : pairs) {
    const auto start = std::chrono::steady_clock::now();
    const RgbdFrame reference(context, f.rgb[p.reference], f.depth[p.reference], k, o.frame);
    const RgbdFrame current(context, f.rgb[p.current], f.depth[p.current], k, o.frame);
    const DenseSolveResult r = AlignRgbdFrames(
        alignment, reference, current, Eigen::Isometry3d::Identity(), o.alignment, o.solver);
    Outcome outcome;
    outcome.ms = Ms(start);
    outcome.refused = r.failed;
    outcome.error = ComputePoseError(p.T_current_reference_truth, r.T_current_reference);
    out.push_back(outcome);
  }
  return out;
}

#ifdef VKSLAM_BENCH_HAVE_PEERS
PeerRgbdFrame PeerFrame(const Folder& f, size_t i) {
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  PeerRgbdFrame p;
  p.width = f.rgb[i].width;
  p.height = f.rgb[i].height;
  p.rgb = reinterpret_cast<const uint8_t*>(f.rgb[i].data.data());
  p.depth = f.depth[i].data.data();
  p.depth_scale = kDepthScale;
  p.fx = k.fx, p.fy = k.fy, p.cx = k.cx, p.cy = k.cy;
  p.timestamp_s = f.frames[i].rgb_timestamp_s;
  return p;
}

std::vector<Outcome> RunOpen3d(const Folder& f, const std::vector<Pair>& pairs,
                               Open3dOdometryTerm term) {
  Open3dOdometryOptions options;
  options.term = term;
  std::vector<Outcome> out;
  for (const Pair& p : pairs) {
    // target = the reference: T_target_source maps current points into the reference frame.
    const OdometryPairResult r =
        RunOpen3dRgbdOdometryPair(PeerFrame(f, p.reference), PeerFrame(f, p.current), options,
                                  /*warmup=*/0, /*runs=*/1);
    const Eigen::Isometry3d T_reference_current = FromPeer(r.T_target_source);
    Outcome outcome;
    outcome.ms = r.wall_ms.empty() ? 0.0 : r.wall_ms.back();
    outcome.refused = !r.success;
    outcome.error = ComputePoseError(p.T_current_reference_truth, T_reference_current.inverse());
    out.push_back(outcome);
  }
  return out;
}
#endif

}  // namespace

json RunWideBaselineBench(const WideBaselineBenchOptions& options) {
  namespace fs = std::filesystem;
  json out = {{"success_rule", Format("error within %.0f cm and %.0f deg of the ground truth's "
                                      "relative pose, not refused",
                                      100 * kSuccessTranslationM, kSuccessRotationDeg)},
              {"start",
               "identity; vkslam: RgbdOdometryOptions defaults through AlignRgbdFrames "
               "(CPU backend), and 'wide preset': WideBaselineFrameDefaults and "
               "WideBaselineSolverDefaults; Open3D: its OdometryOption defaults"},
              {"rows", json::array()}};
  std::printf(
      "\n== wide-baseline RGB-D pairs (each aligned once from identity; recovered = "
      "within %.0f cm / %.0f deg of the ground truth and not refused)\n",
      100 * kSuccessTranslationM, kSuccessRotationDeg);
  std::printf("%-22s %5s %5s %9s %9s  %-30s %9s %9s %9s %8s\n", "folder", "gap s", "pairs",
              "motion cm", "motion deg", "implementation", "recovered", "refused", "median deg",
              "median ms");
  ContextOptions context_options;
  context_options.quiet = true;
  Context context(Backend::kCpu, context_options);
  const std::vector<double> gaps = options.quick ? std::vector<double>{0.5} : options.gaps_s;
  const size_t max_pairs = options.quick ? 4 : 1000;
  for (const std::string& path : options.folders) {
    Folder f;
    f.path = path;
    try {
      const std::string associations = path + "/associations.txt";
      f.frames = ReadTumRgbdFolder(path, fs::exists(associations) ? associations : "");
      f.ground_truth = ReadTumTrajectory(path + "/groundtruth.txt");
      for (const TumFrame& frame : f.frames) {
        f.rgb.push_back(ReadRgbPng(frame.rgb_path));
        f.depth.push_back(ReadDepthPng(frame.depth_path));
      }
    } catch (const std::exception& e) {
      std::printf("SKIP wide-baseline %s: %s\n", path.c_str(), e.what());
      continue;
    }
    const std::string name = fs::path(path).filename().string();
    for (double gap : gaps) {
      const std::vector<Pair> pairs = PairsAt(f, gap, options.start_stride_s, max_pairs);
      if (pairs.empty()) continue;
      std::vector<double> motion_cm, motion_deg;
      for (const Pair& p : pairs) {
        const PoseError m =
            ComputePoseError(Eigen::Isometry3d::Identity(), p.T_current_reference_truth);
        motion_cm.push_back(100 * m.translation_m);
        motion_deg.push_back(m.rotation_deg);
      }
      std::map<std::string, std::vector<Outcome>> results;
      for (AlignmentTerms terms :
           {AlignmentTerms::kHybrid, AlignmentTerms::kPhotometric, AlignmentTerms::kGeometric}) {
        results[std::string("vkslam-cpu ") + EnumName(terms)] =
            RunVkslam(context, f, pairs, terms, /*wide_preset=*/false);
        results[std::string("vkslam-cpu ") + EnumName(terms) + ", wide preset"] =
            RunVkslam(context, f, pairs, terms, /*wide_preset=*/true);
      }
#ifdef VKSLAM_BENCH_HAVE_PEERS
      if (options.peers) {
        results["open3d color"] = RunOpen3d(f, pairs, Open3dOdometryTerm::kColor);
        results["open3d hybrid"] = RunOpen3d(f, pairs, Open3dOdometryTerm::kHybrid);
      }
#endif
      for (const auto& [impl, outcomes] : results) {
        int recovered = 0, refused = 0;
        std::vector<double> deg, ms;
        for (const Outcome& o : outcomes) {
          recovered += o.Recovered() ? 1 : 0;
          refused += o.refused ? 1 : 0;
          deg.push_back(o.error.rotation_deg);
          ms.push_back(o.ms);
        }
        const double median_deg = Summarize(deg).median, median_ms = Summarize(ms).median;
        std::printf("%-22s %5.2f %5zu %9.1f %9.1f  %-30s %6d/%-2zu %9d %9.2f %8.1f\n", name.c_str(),
                    gap, pairs.size(), Summarize(motion_cm).median, Summarize(motion_deg).median,
                    impl.c_str(), recovered, pairs.size(), refused, median_deg, median_ms);
        json per_pair = json::array();
        for (size_t i = 0; i < pairs.size(); ++i) {
          per_pair.push_back({{"reference", f.frames[pairs[i].reference].rgb_timestamp_s},
                              {"current", f.frames[pairs[i].current].rgb_timestamp_s},
                              {"motion_cm", motion_cm[i]},
                              {"motion_deg", motion_deg[i]},
                              {"refused", outcomes[i].refused},
                              {"error_m", outcomes[i].error.translation_m},
                              {"error_deg", outcomes[i].error.rotation_deg}});
        }
        out["rows"].push_back({{"folder", name},
                               {"gap_s", gap},
                               {"implementation", impl},
                               {"pairs", pairs.size()},
                               {"recovered", recovered},
                               {"refused", refused},
                               {"success_rate", double(recovered) / double(pairs.size())},
                               {"median_error_deg", median_deg},
                               {"median_ms", median_ms},
                               {"per_pair", per_pair}});
      }
    }
  }
  return out;
}

}  // namespace bench
}  // namespace vkslam
