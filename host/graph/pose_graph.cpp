// The pose graph data model and its validation (pose_graph.h).
#include "vkslam/host/graph/pose_graph.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "vkslam/engine/error.h"

namespace vkslam {
namespace {

constexpr double kRotationTolerance = 1e-6;
constexpr double kSymmetryTolerance = 1e-9;

// Empty if T is a finite rigid transform (planar in 2D), else why not.
std::string PoseProblem(const Eigen::Isometry3d& T, int dimension) {
  if (!T.matrix().allFinite()) return "has a non-finite value";
  const Eigen::Matrix3d R = T.linear();
  if (!(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), kRotationTolerance) ||
      !(std::abs(R.determinant() - 1.0) < kRotationTolerance)) {
    return "rotation is not orthonormal with determinant +1";
  }
  if (T.matrix().row(3) != Eigen::RowVector4d(0, 0, 0, 1)) return "last row is not (0 0 0 1)";
  if (dimension == 2) {
    const bool planar =
        T.translation().z() == 0.0 && std::abs(R(2, 2) - 1.0) < kRotationTolerance &&
        std::abs(R(0, 2)) < kRotationTolerance && std::abs(R(1, 2)) < kRotationTolerance;
    if (!planar) return "is not planar (z = 0, rotation about z only) in a 2D graph";
  }
  return "";
}

std::string InformationProblem(const Eigen::MatrixXd& information, int size) {
  if (information.rows() != size || information.cols() != size) {
    return "information is " + std::to_string(information.rows()) + "x" +
           std::to_string(information.cols()) + ", not " + std::to_string(size) + "x" +
           std::to_string(size);
  }
  if (!information.allFinite()) return "information has a non-finite value";
  const double largest = information.cwiseAbs().maxCoeff();
  if (!((information - information.transpose()).cwiseAbs().maxCoeff() <=
        kSymmetryTolerance * largest)) {
    return "information is not symmetric";
  }
  Eigen::LLT<Eigen::MatrixXd> llt(information);
  if (llt.info() != Eigen::Success ||
      !(llt.matrixL().toDenseMatrix().diagonal().minCoeff() > 0.0)) {
    return "information is not positive definite";
  }
  return "";
}

// Union-find root with path halving.
int Root(std::vector<int>& parent, int i) {
  while (parent[size_t(i)] != i) {
    parent[size_t(i)] = parent[size_t(parent[size_t(i)])];
    i = parent[size_t(i)];
  }
  return i;
}

}  // namespace

PoseGraph::PoseGraph(int dimension) : dimension_(dimension) {
  if (dimension != 2 && dimension != 3) {
    ThrowInvalidArgument("PoseGraph dimension = " + std::to_string(dimension) + " must be 2 or 3");
  }
}

void PoseGraph::AddNode(int id, const Eigen::Isometry3d& T_world_node) {
  if (id < 0) ThrowInvalidArgument("pose graph node id " + std::to_string(id) + " must be >= 0");
  if (!index_of_id_.emplace(id, int(nodes_.size())).second) {
    ThrowInvalidArgument("pose graph node " + std::to_string(id) + " is already present");
  }
  nodes_.push_back({id, T_world_node});
}

void PoseGraph::AddEdge(const PoseGraphEdge& edge) {
  const int n = information_size();
  if (edge.information.rows() != n || edge.information.cols() != n) {
    ThrowInvalidArgument(
        "pose graph edge " + std::to_string(edge.from_id) + " -> " + std::to_string(edge.to_id) +
        ": information is " + std::to_string(edge.information.rows()) + "x" +
        std::to_string(edge.information.cols()) + ", a " + std::to_string(dimension_) +
        "D graph needs " + std::to_string(n) + "x" + std::to_string(n));
  }
  edges_.push_back(edge);
}

void PoseGraph::AddFixedNode(int id) {
  if (std::find(fixed_ids_.begin(), fixed_ids_.end(), id) == fixed_ids_.end()) {
    fixed_ids_.push_back(id);
  }
}

std::vector<int> PoseGraph::FixedNodeIds() const {
  if (!fixed_ids_.empty()) return fixed_ids_;
  if (nodes_.empty()) return {};
  return {nodes_.front().id};
}

int PoseGraph::NodeIndex(int id) const {
  const auto it = index_of_id_.find(id);
  return it == index_of_id_.end() ? -1 : it->second;
}

const PoseGraphNode& PoseGraph::Node(int id) const {
  const int index = NodeIndex(id);
  if (index < 0) ThrowInvalidArgument("pose graph has no node " + std::to_string(id));
  return nodes_[size_t(index)];
}

void PoseGraph::SetPose(size_t index, const Eigen::Isometry3d& T_world_node) {
  if (index >= nodes_.size()) {
    ThrowInvalidArgument("PoseGraph::SetPose index " + std::to_string(index) +
                         " >= " + std::to_string(nodes_.size()) + " nodes");
  }
  nodes_[index].T_world_node = T_world_node;
}

std::string PoseGraph::Problem() const {
  if (nodes_.empty()) return "pose graph has no nodes";
  for (const PoseGraphNode& node : nodes_) {
    const std::string why = PoseProblem(node.T_world_node, dimension_);
    if (!why.empty()) return "pose graph node " + std::to_string(node.id) + ": pose " + why;
  }
  for (size_t e = 0; e < edges_.size(); ++e) {
    const PoseGraphEdge& edge = edges_[e];
    const std::string name = "pose graph edge " + std::to_string(e) + " (" +
                             std::to_string(edge.from_id) + " -> " + std::to_string(edge.to_id) +
                             "): ";
    for (int id : {edge.from_id, edge.to_id}) {
      if (NodeIndex(id) < 0) return name + "node " + std::to_string(id) + " does not exist";
    }
    if (edge.from_id == edge.to_id) return name + "joins a node to itself";
    std::string why = PoseProblem(edge.T_from_to, dimension_);
    if (!why.empty()) return name + "measurement " + why;
    why = InformationProblem(edge.information, information_size());
    if (!why.empty()) return name + why;
  }
  for (int id : fixed_ids_) {
    if (NodeIndex(id) < 0) return "pose graph fixed node " + std::to_string(id) + " does not exist";
  }
  const std::vector<std::vector<int>> pieces = ConnectedPieces(*this);
  if (pieces.size() > 1) {
    return "pose graph falls into " + std::to_string(pieces.size()) + " unconnected pieces: node " +
           std::to_string(pieces[1].front()) + " is not connected to node " +
           std::to_string(pieces[0].front());
  }
  return "";
}

void PoseGraph::Validate() const {
  const std::string problem = Problem();
  if (!problem.empty()) ThrowInvalidArgument(problem);
}

double Yaw(const Eigen::Isometry3d& T) { return std::atan2(T.linear()(1, 0), T.linear()(0, 0)); }

Eigen::Isometry3d Planar(double x, double y, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const double c = std::cos(yaw), s = std::sin(yaw);
  T.linear().topLeftCorner<2, 2>() << c, -s, s, c;
  T.translation() = Eigen::Vector3d(x, y, 0.0);
  return T;
}

std::vector<std::vector<int>> ConnectedPieces(const PoseGraph& graph) {
  const size_t n = graph.nodes().size();
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  for (const PoseGraphEdge& edge : graph.edges()) {
    const int a = graph.NodeIndex(edge.from_id), b = graph.NodeIndex(edge.to_id);
    if (a < 0 || b < 0) continue;
    parent[size_t(Root(parent, a))] = Root(parent, b);
  }
  std::unordered_map<int, size_t> piece_of_root;
  std::vector<std::vector<int>> pieces;
  for (size_t i = 0; i < n; ++i) {
    const int root = Root(parent, int(i));
    const auto [it, added] = piece_of_root.emplace(root, pieces.size());
    if (added) pieces.emplace_back();
    pieces[it->second].push_back(graph.nodes()[i].id);
  }
  for (std::vector<int>& piece : pieces) std::sort(piece.begin(), piece.end());
  std::sort(pieces.begin(), pieces.end(), [](const std::vector<int>& a, const std::vector<int>& b) {
    return a.front() < b.front();
  });
  return pieces;
}

}  // namespace vkslam
