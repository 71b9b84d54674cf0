// Loop candidates and their verification (loop_closure.h).
#include "vkslam/host/graph/loop_closure.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/host/odometry/rgbd_odometry.h"
#include "vkslam/kernels/core/rigid_transform.h"

namespace vkslam {
namespace {

std::string Fixed(double value, int digits) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", digits, value);
  return text;
}

// The overlap measures of the finest level's terms at a solution.
void FitAt(const RgbdTermEquations& terms, double* photometric_sigma, double* geometric_ratio) {
  *photometric_sigma = terms.photometric_sigma;
  const NormalEquations& g = terms.geometric;
  *geometric_ratio = g.candidates > 0 ? double(g.count) / double(g.candidates) : 0.0;
}

}  // namespace

Matrix6d DiagonalInformation(double sigma_m, double sigma_deg) {
  const double sigma_rad = sigma_deg * M_PI / 180.0;
  Matrix6d information = Matrix6d::Zero();
  information.diagonal() << Eigen::Vector3d::Constant(1.0 / (sigma_m * sigma_m)),
      Eigen::Vector3d::Constant(1.0 / (sigma_rad * sigma_rad));
  return information;
}

std::string LoopClosureOptions::Validate() const {
  FieldCheck check("LoopClosureOptions");
  check.NonNegative("min_time_gap_s", min_time_gap_s)
      .Positive("max_distance_m", max_distance_m)
      .InHalfOpenAbove("max_angle_deg", max_angle_deg, 0.0, 180.0)
      .NonNegative("distance_per_path_m", distance_per_path_m)
      .NonNegative("angle_per_path_deg", angle_per_path_deg)
      .InClosed("min_similarity", min_similarity, -1.0, 1.0)
      .Rule(max_angular_velocity_difference_deg_s > 0.0, "max_angular_velocity_difference_deg_s",
            max_angular_velocity_difference_deg_s, "must be > 0 (infinity disables)")
      .Rule(std::isfinite(appearance_only_similarity) && appearance_only_similarity >= -1.0,
            "appearance_only_similarity", appearance_only_similarity,
            "must be finite and >= -1 (> 1 disables)")
      .InRange("max_candidates", max_candidates, 1, 1000)
      .Nested("alignment", alignment.Validate())
      .Rule(!max_iterations.empty(), "max_iterations", double(max_iterations.size()),
            "must not be empty")
      .InClosed("min_inlier_ratio", min_inlier_ratio, 0.0, 1.0)
      .Positive("max_photometric_sigma", max_photometric_sigma)
      .InClosed("min_geometric_inlier_ratio", min_geometric_inlier_ratio, 0.0, 1.0)
      .InHalfOpenBelow("min_information_ratio", min_information_ratio, 0.0, 1.0)
      .Positive("consistency_translation_m", consistency_translation_m)
      .Positive("consistency_rotation_deg", consistency_rotation_deg)
      .Positive("sigma_m", sigma_m)
      .Positive("sigma_deg", sigma_deg);
  for (int iterations : max_iterations) {
    check.Rule(iterations >= 0, "max_iterations", double(iterations), "entries must be >= 0");
  }
  return check.problem();
}

std::vector<LoopCandidate> FindLoopCandidates(const std::vector<LoopKeyframe>& history,
                                              const LoopKeyframe& query,
                                              const LoopClosureOptions& options) {
  ThrowIfInvalid(options.Validate());
  std::vector<LoopCandidate> candidates;
  for (const LoopKeyframe& old : history) {
    if (query.timestamp_s - old.timestamp_s < options.min_time_gap_s) continue;
    if ((query.angular_velocity_deg_s - old.angular_velocity_deg_s).norm() >
        options.max_angular_velocity_difference_deg_s) {
      continue;
    }
    const double similarity = SignatureSimilarity(old.signature, query.signature);
    if (similarity < options.min_similarity) continue;
    LoopCandidate c;
    c.id = old.id;
    c.similarity = similarity;
    c.gate_m =
        options.max_distance_m + options.distance_per_path_m * std::abs(query.path_m - old.path_m);
    c.gate_deg =
        std::min(180.0, options.max_angle_deg +
                            options.angle_per_path_deg * std::abs(query.path_deg - old.path_deg));
    const Eigen::Isometry3d T_candidate_query =
        old.T_world_keyframe.inverse() * query.T_world_keyframe;
    const bool near = T_candidate_query.translation().norm() <= c.gate_m &&
                      RotationAngleDeg(T_candidate_query.rotation()) <= c.gate_deg;
    if (near) {
      c.T_query_candidate_guess = T_candidate_query.inverse();
    } else if (similarity >= options.appearance_only_similarity) {
      c.appearance_only = true;
      c.gate_m = c.gate_deg = INFINITY;
    } else {
      continue;
    }
    candidates.push_back(c);
  }
  std::stable_sort(
      candidates.begin(), candidates.end(),
      [](const LoopCandidate& a, const LoopCandidate& b) { return a.similarity > b.similarity; });
  if (candidates.size() > size_t(options.max_candidates)) {
    candidates.resize(size_t(options.max_candidates));
  }
  return candidates;
}

LoopVerification VerifyLoop(DenseRgbdAlignment& alignment, const RgbdFrame& candidate,
                            const RgbdFrame& query, const LoopCandidate& loop,
                            const LoopClosureOptions& options) {
  ThrowIfInvalid(options.Validate());
  DenseSolverOptions solver;
  solver.max_iterations = options.max_iterations;
  solver.function_tolerance = 1e-4;
  solver.min_inlier_ratio = 0.0;  // judged below, with the reason named
  solver.max_translation_m = loop.gate_m;
  solver.max_rotation_deg = loop.gate_deg;
  LoopVerification v;
  auto reject = [&](const std::string& why) {
    v.reason = why;
    return v;
  };
  RgbdTermEquations terms;
  const DenseSolveResult forward = AlignRgbdFrames(
      alignment, candidate, query, loop.T_query_candidate_guess, options.alignment, solver, &terms);
  v.evaluations = forward.evaluations;
  if (forward.failed) {
    return reject(std::string("forward alignment failed (") + EnumName(forward.failure) +
                  "): " + forward.message);
  }
  v.T_candidate_query = forward.T_current_reference.inverse();
  v.inlier_ratio = forward.inlier_ratio;
  FitAt(terms, &v.photometric_sigma, &v.geometric_inlier_ratio);
  const AlignmentTerms mode = options.alignment.terms;
  if (v.inlier_ratio < options.min_inlier_ratio) {
    return reject("inlier ratio " + Fixed(v.inlier_ratio, 3) + " < " +
                  Fixed(options.min_inlier_ratio, 3));
  }
  if (mode != AlignmentTerms::kGeometric && v.photometric_sigma > options.max_photometric_sigma) {
    return reject("photometric sigma " + Fixed(v.photometric_sigma, 4) + " > " +
                  Fixed(options.max_photometric_sigma, 4));
  }
  if (mode != AlignmentTerms::kPhotometric &&
      v.geometric_inlier_ratio < options.min_geometric_inlier_ratio) {
    return reject("geometric inlier ratio " + Fixed(v.geometric_inlier_ratio, 3) + " < " +
                  Fixed(options.min_geometric_inlier_ratio, 3));
  }
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(forward.information);
  const double largest = eigen.eigenvalues()(5);
  v.information_ratio = largest > 0.0 ? std::max(0.0, eigen.eigenvalues()(0)) / largest : 0.0;
  if (v.information_ratio < options.min_information_ratio) {
    return reject("information ratio " + std::to_string(v.information_ratio) + " < " +
                  std::to_string(options.min_information_ratio) + " (poorly constrained)");
  }
  // The backward solve starts at the forward result: the two finest levels suffice.
  solver.max_iterations = {options.max_iterations.front(), options.max_iterations.front(), 0};
  solver.max_translation_m = options.consistency_translation_m * 10.0;
  solver.max_rotation_deg = options.consistency_rotation_deg * 10.0;
  const DenseSolveResult backward =
      AlignRgbdFrames(alignment, query, candidate, v.T_candidate_query, options.alignment, solver);
  v.evaluations += backward.evaluations;
  if (backward.failed) {
    return reject(std::string("backward alignment failed (") + EnumName(backward.failure) +
                  "): " + backward.message);
  }
  const PoseError consistency = ComputePoseError(v.T_candidate_query, backward.T_current_reference);
  v.consistency_m = consistency.translation_m;
  v.consistency_deg = consistency.rotation_deg;
  if (v.consistency_m > options.consistency_translation_m ||
      v.consistency_deg > options.consistency_rotation_deg) {
    return reject("forward and backward disagree by " + Fixed(100 * v.consistency_m, 2) + " cm, " +
                  Fixed(v.consistency_deg, 3) + " deg");
  }
  v.information = DiagonalInformation(options.sigma_m, options.sigma_deg);
  v.accepted = true;
  return v;
}

}  // namespace vkslam
