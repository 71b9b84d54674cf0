// Per-correspondence math of ICP (kernels/icp/icp_terms.h), shared by icp_reduce.comp and the CPU
// twin (kernels/icp/icp_terms_cpu.cpp). Residual rows and sums are those of every pose term
// (normal_equations.glsl: ResidualRow, NormalSums, left perturbation delta = (v, w)).
#ifndef VKSLAM_ICP_GLSL
#define VKSLAM_ICP_GLSL

#include "icp_layout.h"
#include "normal_equations.glsl"
#include "se3.glsl"

// A symmetric 3x3 matrix from its upper triangle (xx, xy, xz, yy, yz, zz) stored as two vec4
// (xx xy xz yy | yz zz 0 0).
mat3 SymmetricFromPacked(vec4 a, vec4 b) {
  return mat3(a.x, a.y, a.z, a.y, a.w, b.x, a.z, b.x, b.y);
}

// The combined GICP covariance C_target + R C_source R^T (Segal et al. 2009, eq. 2).
mat3 GicpCovariance(mat3 c_source, mat3 c_target, IcpPush u) {
  mat3 r = RotationOf(u.T_target_source);
  return c_target + r * c_source * transpose(r);
}

// W with W^T W = M^-1 for a symmetric positive definite M: W = L^T for the Cholesky factor
// L L^T of M^-1 (the inverse by cofactors). Columns of the returned matrix are W's rows.
// A non-positive pivot (M singular) gives a zero matrix: the pair then adds nothing.
mat3 WhiteningRows(mat3 m) {
  float det = determinant(m);
  if (!(det > 0.0f)) return mat3(0.0f);
  mat3 inv = inverse(m);
  float l00 = inv[0][0];
  if (!(l00 > 0.0f)) return mat3(0.0f);
  l00 = sqrt(l00);
  float l10 = inv[0][1] / l00;
  float l20 = inv[0][2] / l00;
  float d11 = inv[1][1] - l10 * l10;
  if (!(d11 > 0.0f)) return mat3(0.0f);
  float l11 = sqrt(d11);
  float l21 = (inv[1][2] - l20 * l10) / l11;
  float d22 = inv[2][2] - l20 * l20 - l21 * l21;
  if (!(d22 > 0.0f)) return mat3(0.0f);
  float l22 = sqrt(d22);
  // W = L^T: row 0 = (l00, l10, l20), row 1 = (0, l11, l21), row 2 = (0, 0, l22).
  return mat3(vec3(l00, l10, l20), vec3(0.0f, l11, l21), vec3(0.0f, 0.0f, l22));
}

// IRLS weight w(e) = rho'(e) / e and cost 2 rho(e) of a pair whose residual vector has norm e,
// for the loss u.mode.y with scale k = u.limits.x (in residual units: metres for point-to-point
// and point-to-plane, Mahalanobis units for GICP). L2: e^2; Huber: e^2 for e <= k, else
// 2 k e - k^2; Cauchy: k^2 log(1 + e^2 / k^2); Tukey: k^2 / 3 (1 - (1 - e^2 / k^2)^3) for
// e <= k, else k^2 / 3 (weight 0).
vec2 IcpLossWeightCost(float e2, IcpPush u) {
  int loss = u.mode.y;
  float k = u.limits.x;
  float k2 = k * k;
  if (loss == kRobustHuber) {
    float e = sqrt(e2);
    return e <= k ? vec2(1.0f, e2) : vec2(k / e, 2.0f * k * e - k2);
  }
  if (loss == kRobustCauchy) return vec2(1.0f / (1.0f + e2 / k2), k2 * log(1.0f + e2 / k2));
  if (loss == kRobustTukey) {
    if (e2 >= k2) return vec2(0.0f, k2 / 3.0f);
    float s = 1.0f - e2 / k2;
    return vec2(s * s, k2 / 3.0f * (1.0f - s * s * s));
  }
  return vec2(1.0f, e2);
}

// What one source point adds to the normal equations, given its pair (target_index < 0: none).
// Rows: point-to-point the three axes of q - s; point-to-plane n . (q - s) (one row, the other
// two are zero); GICP the three rows of W (q - s) with W^T W = (C_t + R C_s R^T)^-1. A source
// point without an accepted pair is a rejected candidate and costs u.limits.w (the truncated
// objective: so that dropping a pair never lowers the cost below what a close pair would
// cost). inlier_d2 gets |q - s|^2 of accepted pairs (for the inlier RMSE).
struct IcpPair {
  ResidualRow rows[3];
  int row_count;    // rows in use: 1 (point-to-plane) or 3
  float weight;
  float cost;
  float accepted;   // 1 or 0
  float inlier_d2;  // |q - s|^2 when accepted, else 0
};

IcpPair IcpPairTerm(vec3 p, vec3 n_source, mat3 c_source, vec3 s, vec3 n_target, mat3 c_target,
                    bool found, IcpPush u) {
  IcpPair pair;
  pair.rows[0] = NoResidual(kRowRejected);
  pair.rows[1] = NoResidual(kRowNoCandidate);
  pair.rows[2] = NoResidual(kRowNoCandidate);
  pair.row_count = u.mode.x == kIcpPointToPlane ? 1 : 3;
  pair.weight = 0.0f;
  pair.cost = u.limits.w;
  pair.accepted = 0.0f;
  pair.inlier_d2 = 0.0f;
  if (!found) return pair;
  vec3 q = TransformPoint(u.T_target_source, p);
  vec3 d = q - s;
  float d2 = dot(d, d);
  bool normal_ok = true;
  if (u.mode.z == 1) {
    normal_ok = dot(RotateVector(u.T_target_source, n_source), n_target) >= u.limits.z;
  }
  if (!(d2 <= u.limits.y) || !normal_ok) return pair;
  int metric = u.mode.x;
  float e2 = 0.0f;
  if (metric == kIcpPointToPlane) {
    pair.rows[0] = RowFromPointDerivative(n_target, q, dot(n_target, d));
    e2 = pair.rows[0].translation_r.w * pair.rows[0].translation_r.w;
  } else {
    mat3 w = mat3(1.0f);
    if (metric == kIcpGicp) w = WhiteningRows(GicpCovariance(c_source, c_target, u));
    // GLSL indexes columns: w[k] is row k of W (see WhiteningRows).
    pair.rows[0] = RowFromPointDerivative(w[0], q, dot(w[0], d));
    pair.rows[1] = RowFromPointDerivative(w[1], q, dot(w[1], d));
    pair.rows[2] = RowFromPointDerivative(w[2], q, dot(w[2], d));
    e2 = pair.rows[0].translation_r.w * pair.rows[0].translation_r.w +
         pair.rows[1].translation_r.w * pair.rows[1].translation_r.w +
         pair.rows[2].translation_r.w * pair.rows[2].translation_r.w;
  }
  vec2 wc = IcpLossWeightCost(e2, u);
  pair.weight = wc.x;
  pair.cost = wc.y;
  pair.accepted = 1.0f;
  pair.inlier_d2 = d2;
  return pair;
}

// Adds an IcpPair: its rows with the pair's weight, its cost once, counts (residuals =
// accepted pairs, candidates = source points) and the inlier distance in s7.z.
NormalSums AddIcpPair(NormalSums s, IcpPair pair) {
  ResidualRow r0 = pair.rows[0];
  r0.rotation_flag.w = pair.accepted > 0.0f ? kRowResidual : kRowRejected;
  s = AddResidual(s, r0, pair.weight, pair.cost);
  if (pair.accepted > 0.0f && pair.row_count == 3) {
    ResidualRow r1 = pair.rows[1];
    ResidualRow r2 = pair.rows[2];
    // The pair is counted once: the other rows add only their H, g part.
    NormalSums extra = ZeroSums();
    r1.rotation_flag.w = kRowResidual;
    r2.rotation_flag.w = kRowResidual;
    extra = AddResidual(extra, r1, pair.weight, 0.0f);
    extra = AddResidual(extra, r2, pair.weight, 0.0f);
    extra.s7 = vec4(0.0f);
    s = AddSums(s, extra);
  } else if (pair.accepted <= 0.0f) {
    s.s6.w = s.s6.w + pair.cost;  // an unpaired point's truncated cost (AddResidual adds 0)
  }
  s.s7.z = s.s7.z + pair.inlier_d2;
  return s;
}

#endif
