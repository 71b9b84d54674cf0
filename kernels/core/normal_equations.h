// Normal equations of a least-squares term over a 6-DoF pose, as dense alignment kernels
// return them after their device reduction.
//
// Pose perturbation (used everywhere in vkslam): delta = (v, w), translation first, applied on
// the left, T <- exp(delta) * T. For a residual r(T) the kernels return the Jacobian
// J = d r(exp(delta) T) / d delta at delta = 0, so a warped point p' = T p has
// d p' / d delta = [I, -[p']x]. With weights w_i:
//   H = sum w J^T J (6x6, symmetric), g = sum w J^T r, cost = sum w r^2 (for a robust loss rho
//   with IRLS weights w = rho'(r) / r: sum 2 rho(r), whose gradient g still is),
// and the Gauss-Newton step solves H delta = -g.
#pragma once

#include <cstdint>

#include <Eigen/Core>

namespace vkslam {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

struct NormalEquations {
  Matrix6d H = Matrix6d::Zero();
  Vector6d g = Vector6d::Zero();
  double cost = 0.0;
  int64_t count = 0;       // residuals that entered (inliers after rejection)
  int64_t candidates = 0;  // residuals that could have entered (e.g. valid reference pixels)

  NormalEquations& operator+=(const NormalEquations& other) {
    H += other.H;
    g += other.g;
    cost += other.cost;
    count += other.count;
    candidates += other.candidates;
    return *this;
  }
  // Scales H, g and cost (a term's relative weight); the counts stay.
  NormalEquations Scaled(double weight) const {
    NormalEquations out = *this;
    out.H *= weight;
    out.g *= weight;
    out.cost *= weight;
    return out;
  }
};

}  // namespace vkslam
