// The SE-Sync objective of a pose graph: the cost whose global minima the SE-Sync paper reports
// for the benchmark graphs (Rosen et al., "SE-Sync", IJRR 38(2-3) 2019, Problem 1; the figures
// in data/pose_graphs/README.md).
//
//   f = sum over edges (i -> j) of  kappa_ij |R_j - R_i R~_ij|_F^2 + tau_ij |t_j - t_i - R_i
//   t~_ij|^2
//
// with (R_i, t_i) the rotation and translation of T_world_node of node i, (R~_ij, t~_ij) those of
// the edge's T_from_to, and per edge weights from its information Omega (pose_graph.h), split
// into its translation block Omega_tt and rotation block Omega_RR:
//   3D: tau = 3 / tr(Omega_tt^-1) (Omega_tt the top-left 3x3), kappa = 3 / (2 tr(Omega_RR^-1))
//       (Omega_RR the bottom-right 3x3);
//   2D: tau = 2 / tr(Omega_tt^-1) (the top-left 2x2), kappa = Omega_theta_theta (entry (2, 2)),
//       and R is the 2x2 rotation (the Frobenius norm of the 3x3 embedding is the same).
// No factor 1/2: a Ceres cost of residuals sqrt(kappa) vec(...) and sqrt(tau) (...) is f / 2.
#pragma once

#include "vkslam/host/graph/pose_graph.h"

namespace vkslam {

struct SeSyncWeights {
  double tau = 0.0;    // translation weight, 1 / m^2
  double kappa = 0.0;  // rotation weight (per squared Frobenius unit)
};

// The weights of one edge's `information` (6x6 in 3D, 3x3 in 2D; `dimension` 2 or 3). The
// blocks must be invertible (they are when the information is positive definite), else Error
// (kInvalidArgument).
SeSyncWeights SeSyncEdgeWeights(const Eigen::MatrixXd& information, int dimension);

// f above, for the poses in `graph` (which must pass PoseGraph::Validate(), else Error
// kInvalidArgument). Deterministic: edges summed in order.
double SeSyncObjective(const PoseGraph& graph);

}  // namespace vkslam
