// Closed-form point-to-point (Umeyama) and affine point-to-plane registration
// (closed_form_registration.h).
#include "vkslam/host/solvers/closed_form_registration.h"

#include <cmath>
#include <limits>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "vkslam/engine/error.h"

namespace vkslam {
namespace {

// Rank rules stated in the header.
constexpr double kRigidRankTolerance = 1e-12;   // sigma_2 vs sigma_a sigma_b
constexpr double kAffineRankTolerance = 1e-12;  // eigenvalue vs the largest

std::string Str(const Eigen::Vector3d& p) {
  return "(" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ", " + std::to_string(p.z()) +
         ")";
}

void CheckPoints(const std::vector<Eigen::Vector3d>& points, const char* function,
                 const char* name) {
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      ThrowInvalidArgument(std::string(function) + ": " + name + "[" + std::to_string(i) +
              "] = " + Str(points[i]) + " is not finite");
    }
  }
}

void CheckSize(size_t size, size_t expected, const char* function, const char* name) {
  if (size != expected) {
    ThrowInvalidArgument(std::string(function) + ": " + name + " has " + std::to_string(size) +
            " entries, a has " + std::to_string(expected));
  }
}

// Validates what FitRigidPointToPoint and FitAffinePointToPlane share; returns the weights (all
// 1 without `weights`).
std::vector<double> CheckedWeights(const std::vector<Eigen::Vector3d>& a,
                                   const std::vector<Eigen::Vector3d>& b,
                                   const std::vector<double>* weights, const char* function) {
  CheckSize(b.size(), a.size(), function, "b");
  if (weights != nullptr) CheckSize(weights->size(), a.size(), function, "weights");
  CheckPoints(a, function, "a");
  CheckPoints(b, function, "b");
  std::vector<double> w = weights != nullptr ? *weights : std::vector<double>(a.size(), 1.0);
  size_t nonzero = 0;
  for (size_t i = 0; i < w.size(); ++i) {
    if (!std::isfinite(w[i]) || w[i] < 0.0) {
      ThrowInvalidArgument(std::string(function) + ": weights[" + std::to_string(i) +
              "] = " + std::to_string(w[i]) + " must be finite and >= 0");
    }
    if (w[i] > 0.0) ++nonzero;
  }
  if (nonzero < 3) {
    ThrowInvalidArgument(std::string(function) + ": " + std::to_string(nonzero) + " of " +
            std::to_string(a.size()) + " pairs have a non-zero weight, needs at least 3");
  }
  return w;
}

// Weighted centroid over the pairs of non-zero weight (zero weights are skipped, not
// multiplied, so they contribute exactly nothing).
Eigen::Vector3d Centroid(const std::vector<Eigen::Vector3d>& p, const std::vector<double>& w,
                         double w_sum) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < p.size(); ++i) {
    if (w[i] > 0.0) sum += w[i] * p[i];
  }
  return sum / w_sum;
}

double WeightSum(const std::vector<double>& w) {
  double sum = 0.0;
  for (double x : w) sum += x;
  return sum;
}

// The rotation U S V^T with S = diag(1, 1, det(U) det(V)) (Umeyama eqs. 39-40 and 43): the
// nearest proper rotation to U D V^T.
Eigen::Matrix3d ProperRotation(const Eigen::JacobiSVD<Eigen::Matrix3d>& svd, double* s3) {
  *s3 = svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0 ? -1.0 : 1.0;
  Eigen::Vector3d s(1.0, 1.0, *s3);
  return svd.matrixU() * s.asDiagonal() * svd.matrixV().transpose();
}

// Minimum-norm solution of the symmetric positive semi-definite system H x = g over the
// eigenvectors whose eigenvalue exceeds tolerance * the largest; returns the rank.
template <int N>
int SolvePseudoInverse(const Eigen::Matrix<double, N, N>& H, const Eigen::Matrix<double, N, 1>& g,
                       double tolerance, Eigen::Matrix<double, N, 1>* x,
                       Eigen::Matrix<double, N, 1>* eigenvalues) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> eig(H);
  const Eigen::Matrix<double, N, 1>& lambda = eig.eigenvalues();  // ascending
  const double cutoff = tolerance * lambda(N - 1);
  x->setZero();
  int rank = 0;
  for (int k = 0; k < N; ++k) {
    if (lambda(k) > cutoff && lambda(k) > 0.0) {
      const auto v = eig.eigenvectors().col(k);
      *x += v * (v.dot(g) / lambda(k));
      ++rank;
    }
  }
  if (eigenvalues != nullptr) *eigenvalues = lambda;
  return rank;
}

}  // namespace

RigidFit FitRigidPointToPoint(const std::vector<Eigen::Vector3d>& a,
                              const std::vector<Eigen::Vector3d>& b,
                              const std::vector<double>* weights, bool with_scale) {
  const std::vector<double> w = CheckedWeights(a, b, weights, "FitRigidPointToPoint");
  const double w_sum = WeightSum(w);

  // Umeyama eqs. 34-38 with weights: means, variance of a, cross-covariance
  // Sigma_ab = sum w (b - mu_b)(a - mu_a)^T / sum w.
  const Eigen::Vector3d mu_a = Centroid(a, w, w_sum);
  const Eigen::Vector3d mu_b = Centroid(b, w, w_sum);
  double var_a = 0.0, var_b = 0.0;
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    if (w[i] == 0.0) continue;
    const Eigen::Vector3d da = a[i] - mu_a;
    const Eigen::Vector3d db = b[i] - mu_b;
    var_a += w[i] * da.squaredNorm();
    var_b += w[i] * db.squaredNorm();
    sigma += w[i] * db * da.transpose();
  }
  var_a /= w_sum;
  var_b /= w_sum;
  sigma /= w_sum;

  RigidFit fit;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();  // descending
  // rank(Sigma) >= 2 (= m - 1) is the condition of Umeyama's theorem for a unique rotation.
  fit.degenerate = !(d(1) > kRigidRankTolerance * std::sqrt(var_a * var_b));
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  double s3 = 1.0;
  if (d(0) > 0.0) R = ProperRotation(svd, &s3);
  if (with_scale && var_a > 0.0) {
    fit.scale = (d(0) + d(1) + s3 * d(2)) / var_a;  // eq. 42: c = tr(D S) / sigma_a^2
  }
  fit.T.linear() = R;
  fit.T.translation() = mu_b - fit.scale * R * mu_a;  // eq. 41

  double sq = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (w[i] == 0.0) continue;
    sq += w[i] * (fit.scale * (R * (a[i] - mu_a)) - (b[i] - mu_b)).squaredNorm();
  }
  fit.rmse = std::sqrt(sq / w_sum);
  return fit;
}

AffineFit FitAffinePointToPlane(const std::vector<Eigen::Vector3d>& a,
                                const std::vector<Eigen::Vector3d>& b,
                                const std::vector<Eigen::Vector3d>& normals_at_b,
                                const std::vector<double>* weights) {
  const char* kFunction = "FitAffinePointToPlane";
  CheckSize(normals_at_b.size(), a.size(), kFunction, "normals_at_b");
  const std::vector<double> w = CheckedWeights(a, b, weights, kFunction);
  CheckPoints(normals_at_b, kFunction, "normals_at_b");
  const double w_sum = WeightSum(w);

  // Centre both sets and scale a to unit RMS radius s: with a'' = (a - mu_a) / s and
  // b' = b - mu_b, A a + t - b = B a'' + t'' - b' where B = s A, t'' = t + A mu_a - mu_b. All
  // 12 columns of the design [n (x) a'', n] are then dimensionless and of similar size.
  const Eigen::Vector3d mu_a = Centroid(a, w, w_sum);
  const Eigen::Vector3d mu_b = Centroid(b, w, w_sum);
  double var_a = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (w[i] > 0.0) var_a += w[i] * (a[i] - mu_a).squaredNorm();
  }
  const double s = var_a > 0.0 ? std::sqrt(var_a / w_sum) : 1.0;

  using Matrix12d = Eigen::Matrix<double, 12, 12>;
  using Vector12d = Eigen::Matrix<double, 12, 1>;
  Matrix12d H = Matrix12d::Zero();
  Vector12d g = Vector12d::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    if (w[i] == 0.0) continue;
    const Eigen::Vector3d& n = normals_at_b[i];
    const Eigen::Vector3d p = (a[i] - mu_a) / s;
    // Residual row: sum_rc n_r B_rc p_c + n . t'' - n . b'.
    Vector12d j;
    for (int r = 0; r < 3; ++r) j.segment<3>(3 * r) = n(r) * p;
    j.segment<3>(9) = n;
    H.selfadjointView<Eigen::Lower>().rankUpdate(j, w[i]);
    g += (w[i] * n.dot(b[i] - mu_b)) * j;
  }
  H = H.selfadjointView<Eigen::Lower>();

  AffineFit fit;
  Vector12d x, lambda;
  fit.rank = SolvePseudoInverse<12>(H, g, kAffineRankTolerance, &x, &lambda);
  fit.degenerate = fit.rank < 12;
  fit.condition =
      fit.degenerate ? std::numeric_limits<double>::infinity() : std::sqrt(lambda(11) / lambda(0));
  for (int r = 0; r < 3; ++r) fit.A.row(r) = x.segment<3>(3 * r).transpose() / s;
  fit.t = x.segment<3>(9) - fit.A * mu_a + mu_b;

  // Nearest rotation to A, then the t minimising the point-to-plane cost for that rotation:
  // (sum w n n^T) t = sum w n (n . (b - R a)).
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(fit.A, Eigen::ComputeFullU | Eigen::ComputeFullV);
  double s3 = 1.0;
  const Eigen::Matrix3d R = ProperRotation(svd, &s3);
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  Eigen::Vector3d h = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    if (w[i] == 0.0) continue;
    const Eigen::Vector3d& n = normals_at_b[i];
    M += w[i] * n * n.transpose();
    // Centred, so that the sum does not lose digits to a far-away origin.
    h += (w[i] * n.dot((b[i] - mu_b) - R * (a[i] - mu_a))) * n;
  }
  Eigen::Vector3d dt;
  SolvePseudoInverse<3>(M, h, kAffineRankTolerance, &dt, nullptr);
  fit.T_rigid.linear() = R;
  fit.T_rigid.translation() = mu_b - R * mu_a + dt;
  return fit;
}

}  // namespace vkslam
