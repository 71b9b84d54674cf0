// Loop closure for RGB-D keyframes: which old keyframes to try (FindLoopCandidates) and whether
// a tried pair really shows one place (VerifyLoop).
//
// Candidates. A keyframe j is a candidate for the newest keyframe q when
//  - it is at least min_time_gap_s older (younger ones are odometry's business);
//  - its estimated pose is near q's under the accumulated uncertainty: the relative pose
//    T_j^-1 T_q has |t| <= max_distance_m + distance_per_path_m * (the odometry path length from
//    j to q, metres) and an angle <= max_angle_deg + angle_per_path_deg * (the rotation path,
//    degrees): drift grows with the path travelled, so the older and farther the candidate the
//    wider the gate;
//  - it looks like q: SignatureSimilarity (keyframe_signature.h) >= min_similarity;
//  - and the camera turned alike at both: the difference of the two angular velocities
//    (camera frame, from the odometry) <= max_angular_velocity_difference_deg_s. A Kinect's
//    rolling shutter and exposure smear a frame along its motion, so two frames of one place
//    taken while turning differently do not fit exactly: on tum_fr1_rpy_mid_15hz verified
//    loops were off by about 1 deg per 50 deg/s of that difference (up to 3.5 deg and 5 cm at
//    120 deg/s), and by at most 1.3 deg below 70 deg/s, whatever the viewpoints' separation.
// When drift is larger than the gate, a keyframe outside it still becomes a candidate if it
// looks very much like q (similarity >= appearance_only_similarity); it is then aligned from
// the identity (two views that alike are close) with the wide-baseline preset. Candidates are
// ranked by similarity; at most max_candidates are returned.
//
// Verification (VerifyLoop), on the dense RGB-D alignment (host/odometry/rgbd_odometry.h)
// between the two keyframes' frames:
//  1. forward: T_query_candidate solved from the guess; the update from the guess must stay
//     within the candidate's gate (a correction larger than the drift allows is not a loop);
//  2. the fit at the solution: inlier ratio >= min_inlier_ratio, the photometric Student-t
//     scale <= max_photometric_sigma and the geometric association ratio
//     >= min_geometric_inlier_ratio (the odometry's overlap tests, stricter);
//  3. conditioning: the information's smallest eigenvalue over its largest, with rotations
//     scaled to metres at 1 m, >= min_information_ratio (a wall seen head-on leaves the motion
//     along it free: such a pair constrains too little to close a loop);
//  4. consistency (pairwise): the backward alignment (the roles swapped, from the forward
//     result inverted) must land within consistency_translation_m / consistency_rotation_deg
//     of the forward one; a false minimum of one direction rarely is one of the other.
// The accepted measurement is the forward result, with a diagonal information from
// sigma_m / sigma_deg per axis (rgbd_slam.h, "Edge information", says why not the dense H).
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "vkslam/host/graph/keyframe_signature.h"
#include "vkslam/host/solvers/dense_pose_solver.h"
#include "vkslam/kernels/rgbd/rgbd_alignment.h"
#include "vkslam/kernels/rgbd/rgbd_frame.h"

namespace vkslam {

// Rejected with Error (kInvalidArgument) naming the field when outside the ranges given here.
struct LoopClosureOptions {
  // Candidates.
  double min_time_gap_s = 3.0;                          // >= 0
  double max_distance_m = 0.10;                         // > 0
  double max_angle_deg = 10.0;                          // (0, 180]
  double distance_per_path_m = 0.05;                    // >= 0, gate growth per metre travelled
  double angle_per_path_deg = 0.02;                     // >= 0, gate growth per degree turned
  double min_similarity = 0.5;                          // [-1, 1]
  double max_angular_velocity_difference_deg_s = 60.0;  // > 0 (infinity disables)
  double appearance_only_similarity = 0.9;              // [-1, 1]; > 1 disables
  int max_candidates = 1;                               // >= 1
  // Verification.
  RgbdAlignmentOptions alignment;           // the terms (hybrid by default)
  // Per level, as DenseSolverOptions::max_iterations (from a guess within the drift, 4 per level
  // gave the loops of 6 to 0.01 mm on the 15 Hz part, in 10 % less time).
  std::vector<int> max_iterations = {4};
  double min_inlier_ratio = 0.5;            // [0, 1]
  double max_photometric_sigma = 0.06;      // > 0
  double min_geometric_inlier_ratio = 0.3;  // [0, 1]
  double min_information_ratio = 1e-4;      // [0, 1)
  double consistency_translation_m = 0.01;  // > 0
  double consistency_rotation_deg = 0.5;    // > 0
  double sigma_m = 0.03;   // > 0, the accepted edge's translation deviation per axis
  double sigma_deg = 1.0;  // > 0, its rotation deviation per axis

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

// What the candidate search knows of a keyframe.
struct LoopKeyframe {
  int id = 0;
  double timestamp_s = 0.0;
  Eigen::Isometry3d T_world_keyframe = Eigen::Isometry3d::Identity();  // current estimate
  double path_m = 0.0;    // odometry path length from the first keyframe to this one
  double path_deg = 0.0;  // odometry rotation path (sum of relative angles), degrees
  // The camera's angular velocity at the keyframe (camera frame, deg/s), from the odometry.
  Eigen::Vector3d angular_velocity_deg_s = Eigen::Vector3d::Zero();
  KeyframeSignature signature;
};

struct LoopCandidate {
  int id = 0;                    // the old keyframe's id
  double similarity = 0.0;       // SignatureSimilarity with the query
  bool appearance_only = false;  // outside the pose gate, admitted by appearance
  // The guess for T_query_candidate: the estimates' relative pose, identity if appearance_only.
  Eigen::Isometry3d T_query_candidate_guess = Eigen::Isometry3d::Identity();
  double gate_m = 0.0;  // the gate at this candidate (infinite if appearance_only)
  double gate_deg = 0.0;
};

// The 6x6 information (g2o order: translation, then rotation) of independent axes with these
// deviations (metres, degrees; each > 0).
Matrix6d DiagonalInformation(double sigma_m, double sigma_deg);

// Candidates among `history` (older keyframes, any order) for `query`, best first.
// Error (kInvalidArgument) for bad options.
std::vector<LoopCandidate> FindLoopCandidates(const std::vector<LoopKeyframe>& history,
                                              const LoopKeyframe& query,
                                              const LoopClosureOptions& options);

struct LoopVerification {
  bool accepted = false;
  std::string reason;  // why not accepted (empty if accepted)
  // The measurement T_candidate_query (the pose of the query keyframe in the candidate's frame:
  // a PoseGraphEdge from the candidate to the query) and its 6x6 information, g2o order.
  Eigen::Isometry3d T_candidate_query = Eigen::Isometry3d::Identity();
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  double inlier_ratio = 0.0;
  double photometric_sigma = 0.0;
  double geometric_inlier_ratio = 0.0;
  double information_ratio = 0.0;
  double consistency_m = 0.0;  // forward vs backward
  double consistency_deg = 0.0;
  int evaluations = 0;  // both directions
};

// Verifies `candidate` (older) against `query` (the newest keyframe), frames built on one
// context with the same options. Error (kInvalidArgument) for bad options or frames.
LoopVerification VerifyLoop(DenseRgbdAlignment& alignment, const RgbdFrame& candidate,
                            const RgbdFrame& query, const LoopCandidate& loop,
                            const LoopClosureOptions& options);

}  // namespace vkslam
