// Chordal initialisation of a pose graph: rotations from the chordal relaxation, then
// translations given those rotations, both as sparse linear least squares (Carlone, Tron,
// Daniilidis and Dellaert, "Initialization techniques for 3D SLAM: a survey on rotation
// estimation and its use in pose graph optimization", ICRA 2015, section IV; Martinec and
// Pajdla, CVPR 2007).
//
// 1. Rotations. Relax R_i in SO(d) to any d x d matrix and minimise the chordal cost
//      sum over edges kappa_ij |R_j - R_i R~_ij|_F^2
//    (kappa from sesync_objective.h) with the gauge nodes' rotations held at their values. The
//    cost separates by rows: row k of R_j = row k of R_i times R~_ij, so 3D solves one sparse
//    3n x 3n system for three right-hand sides (the rows). 2D uses the structure of SO(2): a
//    rotation is its first column (cos, sin), R_j e1 = R~_ij R_i e1 for planar rotations, and
//    |R_j - R_i R~|_F^2 = 2 |R_j e1 - R~ R_i e1|^2, so the same cost is a 2n x 2n system.
//    Each node's solution is then projected onto SO(d): 3D by SVD, U diag(1, 1, det(U V^T)) V^T
//    (the nearest rotation in Frobenius norm, determinant fixed to +1); 2D by normalising the
//    column (the same projection for a matrix of the form [c -s; s c]).
// 2. Translations. Given the rotations, minimise sum tau_ij |t_j - t_i - R_i t~_ij|^2 exactly
//    (the translation part of the SE-Sync objective), the gauge nodes' translations held: a
//    weighted graph Laplacian, n x n, d right-hand sides.
// Both systems are symmetric positive definite (the graph is connected and at least one node is
// held) and are solved by Eigen's SimplicialLDLT (sparse Cholesky with a fill-reducing AMD
// ordering): they are normal equations of small-bandwidth graphs, where LDL^T is several times
// faster than SparseQR on the rectangular system, and the weights keep them well conditioned
// enough for double precision.
//
// With noise-free measurements the result is the true poses (relative to the gauge) to rounding.
// With noise it is an approximation, close enough on the benchmark graphs for a local solver to
// reach the global optimum (pose_graph_optimizer.h); it is not robust to false loop closures.
#pragma once

#include "vkslam/host/graph/pose_graph.h"

namespace vkslam {

// `graph` with every node's pose replaced by the chordal estimate, except the nodes of
// graph.FixedNodeIds(), which keep theirs; edges and fixed ids unchanged. The input must pass
// PoseGraph::Validate() (else Error kInvalidArgument). Single-threaded and deterministic.
PoseGraph ChordalInitialisation(const PoseGraph& graph);

}  // namespace vkslam
