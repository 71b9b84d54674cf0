// Chordal initialisation (chordal_initialisation.h).
#include "vkslam/host/graph/chordal_initialisation.h"

#include <Eigen/SVD>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <string>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/host/graph/sesync_objective.h"

namespace vkslam {
namespace {

using Triplets = std::vector<Eigen::Triplet<double>>;

// Solves H x = b for the free unknowns, blocks of `block` rows per free node.
Eigen::MatrixXd SolveSpd(int rows, const Triplets& triplets, const Eigen::MatrixXd& b,
                         const char* what) {
  Eigen::SparseMatrix<double> H(rows, rows);
  H.setFromTriplets(triplets.begin(), triplets.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(H);
  if (ldlt.info() != Eigen::Success) {
    throw Error(Error::Category::kInvalidArgument,
                std::string("ChordalInitialisation: the ") + what +
                    " system is singular (a graph with too weak constraints)");
  }
  Eigen::MatrixXd x = ldlt.solve(b);
  if (!x.allFinite()) {
    throw Error(Error::Category::kInvalidArgument,
                std::string("ChordalInitialisation: the ") + what + " solution is not finite");
  }
  return x;
}

// Adds the block terms of a residual w |x_j - A x_i|^2 (x_i, x_j blocks of size m) to H and b;
// a held endpoint (variable index -1) moves its known value to b.
void AddRelation(int vi, int vj, const Eigen::MatrixXd& A, double w, const Eigen::MatrixXd& known_i,
                 const Eigen::MatrixXd& known_j, Triplets* H, Eigen::MatrixXd* b) {
  const int m = int(A.rows());
  if (vi >= 0 && vj >= 0) {
    for (int r = 0; r < m; ++r) {
      H->emplace_back(vj * m + r, vj * m + r, w);
      H->emplace_back(vi * m + r, vi * m + r, 0.0);
      for (int c = 0; c < m; ++c) {
        // w A^T A = w I for a rotation A; written out so that any A is right.
        double ata = 0.0;
        for (int k = 0; k < m; ++k) ata += A(k, r) * A(k, c);
        H->emplace_back(vi * m + r, vi * m + c, w * ata);
        H->emplace_back(vi * m + r, vj * m + c, -w * A(c, r));  // -w A^T
        H->emplace_back(vj * m + r, vi * m + c, -w * A(r, c));  // -w A
      }
    }
  } else if (vj >= 0) {  // i held: w |x_j - A x_i|^2, x_i known
    for (int r = 0; r < m; ++r) H->emplace_back(vj * m + r, vj * m + r, w);
    b->middleRows(vj * m, m) += w * A * known_i;
  } else if (vi >= 0) {  // j held
    for (int r = 0; r < m; ++r) {
      for (int c = 0; c < m; ++c) {
        double ata = 0.0;
        for (int k = 0; k < m; ++k) ata += A(k, r) * A(k, c);
        H->emplace_back(vi * m + r, vi * m + c, w * ata);
      }
    }
    b->middleRows(vi * m, m) += w * A.transpose() * known_j;
  }
}

}  // namespace

PoseGraph ChordalInitialisation(const PoseGraph& graph) {
  graph.Validate();
  const int d = graph.dimension();
  const size_t n = graph.nodes().size();
  std::vector<int> variable(n, 0);
  for (int id : graph.FixedNodeIds()) variable[size_t(graph.NodeIndex(id))] = -1;
  int free = 0;
  for (size_t i = 0; i < n; ++i) {
    if (variable[i] == 0) variable[i] = free++;
  }
  PoseGraph out = graph;
  if (free == 0) return out;

  std::vector<SeSyncWeights> weights;
  weights.reserve(graph.edges().size());
  for (const PoseGraphEdge& e : graph.edges())
    weights.push_back(SeSyncEdgeWeights(e.information, d));

  // Rotations. 3D: unknowns are the rows of R_i (as columns), A = R~^T, 3 right-hand sides.
  // 2D: the unknown is R_i e1, A = R~ (2x2), weight 2 kappa, 1 right-hand side.
  const int m = d;
  const int rhs = d == 3 ? 3 : 1;
  auto rotation_unknown = [&](const Eigen::Matrix3d& R) -> Eigen::MatrixXd {
    if (d == 3) return R.transpose();  // column k = row k of R
    return R.topLeftCorner<2, 1>();
  };
  Triplets H;
  H.reserve(graph.edges().size() * size_t(4 * m * m));
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(free * m, rhs);
  for (size_t e = 0; e < graph.edges().size(); ++e) {
    const PoseGraphEdge& edge = graph.edges()[e];
    const int i = graph.NodeIndex(edge.from_id), j = graph.NodeIndex(edge.to_id);
    const Eigen::Matrix3d Rm = edge.T_from_to.linear();
    const Eigen::MatrixXd A =
        d == 3 ? Eigen::MatrixXd(Rm.transpose()) : Eigen::MatrixXd(Rm.topLeftCorner<2, 2>());
    const double w = d == 3 ? weights[e].kappa : 2.0 * weights[e].kappa;
    AddRelation(variable[size_t(i)], variable[size_t(j)], A, w,
                rotation_unknown(graph.nodes()[size_t(i)].T_world_node.linear()),
                rotation_unknown(graph.nodes()[size_t(j)].T_world_node.linear()), &H, &b);
  }
  const Eigen::MatrixXd x = SolveSpd(free * m, H, b, "rotation");
  std::vector<Eigen::Matrix3d> R(n);
  for (size_t i = 0; i < n; ++i) {
    if (variable[i] < 0) {
      R[i] = graph.nodes()[i].T_world_node.linear();
    } else if (d == 3) {
      const Eigen::Matrix3d M = x.middleRows(variable[i] * 3, 3).transpose();
      Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Vector3d s(1.0, 1.0,
                        (svd.matrixU() * svd.matrixV().transpose()).determinant() > 0 ? 1.0 : -1.0);
      R[i] = svd.matrixU() * s.asDiagonal() * svd.matrixV().transpose();
    } else {
      const Eigen::Vector2d u = x.middleRows(variable[i] * 2, 2).col(0);
      R[i] = Planar(0, 0, std::atan2(u.y(), u.x())).linear();
    }
  }

  // Translations: |t_j - A t_i - c|^2 with A = I, c = R_i t~ folded into b.
  Triplets L;
  L.reserve(graph.edges().size() * 4);
  Eigen::MatrixXd bt = Eigen::MatrixXd::Zero(free, d);
  const Eigen::MatrixXd one = Eigen::MatrixXd::Identity(1, 1);
  for (size_t e = 0; e < graph.edges().size(); ++e) {
    const PoseGraphEdge& edge = graph.edges()[e];
    const size_t i = size_t(graph.NodeIndex(edge.from_id)), j = size_t(graph.NodeIndex(edge.to_id));
    const double w = weights[e].tau;
    const Eigen::RowVectorXd c = (R[i] * edge.T_from_to.translation()).head(d).transpose();
    const int vi = variable[i], vj = variable[j];
    // t_j - t_i = c: AddRelation with known values for held nodes, then the constant c.
    AddRelation(vi, vj, one, w, graph.nodes()[i].T_world_node.translation().head(d).transpose(),
                graph.nodes()[j].T_world_node.translation().head(d).transpose(), &L, &bt);
    if (vj >= 0) bt.row(vj) += w * c;
    if (vi >= 0) bt.row(vi) -= w * c;
  }
  const Eigen::MatrixXd t = SolveSpd(free, L, bt, "translation");
  for (size_t i = 0; i < n; ++i) {
    if (variable[i] < 0) continue;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R[i];
    T.translation().head(d) = t.row(variable[i]).transpose();
    out.SetPose(i, T);
  }
  return out;
}

}  // namespace vkslam
