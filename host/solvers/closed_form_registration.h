// Closed-form registration of matched point pairs: the solvers an ICP iteration, an initial
// alignment or a test oracle calls once correspondences (a_i, b_i) are known.
//
// Frames: a_i are points in a "source" frame A, b_i the matched points in a "target" frame B;
// every transform returned maps A into B (b ≈ T a, i.e. T = T_B_A). Units are the caller's
// (metres everywhere in vkslam); rotations are proper (det +1).
//
// Weights: optional, one per pair, finite and >= 0; a pair of weight 0 contributes nothing
// (exactly: it is skipped, so it cannot perturb a sum), and the result is invariant to scaling
// all weights by a positive constant. nullptr means every weight is 1.
//
// Everything is computed in double, on points centred at their weighted centroids (and, for the
// affine solver, scaled to unit RMS radius), so the result does not depend on where the origin
// is or on the unit. On exact data (b_i = T a_i) both solvers return T to about 1e-12 relative.
//
// Errors (vkslam::Error, kInvalidArgument, naming the array and the first offending index):
// arrays of different sizes; a non-finite point or normal (whatever its weight); a negative or
// non-finite weight; fewer than 3 pairs of non-zero weight. A configuration that does not
// determine the answer (collinear points; a planar scene for the affine solver) is not an
// error: it is reported through `degenerate` / `rank`, and the returned transform is then one of
// the minimisers, never NaN.
// Nothing the caller passed is modified; no state is kept; the functions are thread-safe.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vkslam {

// Weighted point-to-point alignment (Umeyama 1991, "Least-squares estimation of transformation
// parameters between two point patterns", IEEE TPAMI 13(4); Horn 1987 for the rigid case): the
// rotation R, translation t and (optionally) scale c minimising
//     sum_i w_i |c R a_i + t - b_i|^2.
struct RigidFit {
  // R = T.linear(), t = T.translation(): b_i ≈ scale * R a_i + t. With scale == 1 this is the
  // rigid T_B_A; with a scale it is the rotation and translation part of the similarity.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  double scale = 1.0;  // c; exactly 1 unless with_scale
  // The rotation is not determined: the weighted cross-covariance of the centred pairs has rank
  // < 2 (its second singular value is below 1e-12 sigma_a sigma_b, the product of the two sets'
  // RMS radii: collinear or coincident points, in a or in b). T then still minimises the cost
  // (for coincident points R = identity and t maps centroid onto centroid).
  bool degenerate = false;
  // sqrt(sum_i w_i |c R a_i + t - b_i|^2 / sum_i w_i), in the points' unit.
  double rmse = 0.0;
};

// a, b: the pairs (a[i] matches b[i]); weights: nullptr or a.size() values. with_scale: also
// estimate c > 0 (Umeyama eq. 42); otherwise c = 1 (Horn / Kabsch).
RigidFit FitRigidPointToPoint(const std::vector<Eigen::Vector3d>& a,
                              const std::vector<Eigen::Vector3d>& b,
                              const std::vector<double>* weights = nullptr,
                              bool with_scale = false);

// Weighted point-to-plane alignment with an AFFINE model, in closed form: the A (3x3) and t
// minimising
//     sum_i w_i (n_i . (A a_i + t - b_i))^2,
// n_i the normal at b_i, are the solution of one linear least-squares problem in 12 unknowns
// (A row-major, then t), solved through its 12x12 normal equations with a rank-revealing
// symmetric eigendecomposition (minimum-norm solution over the determined subspace). The rigid
// estimate then takes the rotation nearest to A in the Frobenius norm (polar decomposition by
// SVD, det forced to +1) and re-solves t for that rotation (3x3 normal equations, same rank
// rule). A single ICP step uses it where the linearised rigid solver would need a small-angle
// assumption; the affine part also measures how far the data are from rigid.
struct AffineFit {
  // The affine solution: n_i . (A a_i + t - b_i) ≈ 0.
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  // The rigid estimate T_B_A: rotation nearest to A, translation re-solved for it.
  Eigen::Isometry3d T_rigid = Eigen::Isometry3d::Identity();
  // Numerical rank of the 12x12 normal matrix (eigenvalues above 1e-12 of the largest, i.e.
  // singular values of the design above 1e-6 of the largest). 12 = all unknowns determined. A
  // single plane (one normal) gives at most 3, a box's six faces give 12.
  int rank = 0;
  // 2-norm condition number of the weighted design matrix after centring and scaling
  // (sqrt(lambda_max / lambda_min) of the normal matrix); +infinity when rank < 12.
  double condition = 0.0;
  bool degenerate = false;  // rank < 12: A (and possibly T_rigid) is not determined
};

// a, b, normals_at_b: one entry per pair; normals need not be unit (a normal of length k weights
// its residual by k^2) and (0, 0, 0) contributes nothing; weights: nullptr or a.size() values.
AffineFit FitAffinePointToPlane(const std::vector<Eigen::Vector3d>& a,
                                const std::vector<Eigen::Vector3d>& b,
                                const std::vector<Eigen::Vector3d>& normals_at_b,
                                const std::vector<double>* weights = nullptr);

}  // namespace vkslam
