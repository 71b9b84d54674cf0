// Pose graphs: nodes with absolute poses, edges with measured relative poses and their
// information, as the g2o files of the SLAM benchmarks store them (host/graph/g2o_file.h).
//
// Frames and conventions
// - A node's pose T_world_node maps node points into the world frame (metres, rotation matrix).
// - An edge's measurement T_from_to is the pose of node `to_id` in the frame of node `from_id`:
//   noise-free, T_world_to = T_world_from * T_from_to.
// - Dimension 3: poses in SE(3). Dimension 2: poses in SE(2), held as an Isometry3d in the plane
//   z = 0 rotating about z only (yaw); Yaw() and Planar() convert.
// - Information (inverse covariance) of the measurement's error, symmetric positive definite:
//     3D: 6x6, rows (tx, ty, tz, rx, ry, rz): translation first, then rotation, as g2o's
//         EDGE_SE3:QUAT;
//     2D: 3x3, rows (x, y, theta), as g2o's EDGE_SE2.
//   The error it weights is g2o's, expressed in the measurement's frame (pose_graph_optimizer.h).
// - Edge kind: odometry when to_id == from_id + 1, else loop closure.
// - Gauge: the nodes in fixed_ids() are held where they are by solvers; when none is given, the
//   first node added is (FixedNodeIds()).
//
// A PoseGraph is a plain value: building one checks only what keeps it consistent (unique
// non-negative ids, the dimension of each matrix); Validate() checks the rest and names the
// broken rule.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <string>
#include <unordered_map>
#include <vector>

#include "vkslam/engine/enum_names.h"

namespace vkslam {

enum class PoseGraphEdgeKind {
  kOdometry,  // to_id == from_id + 1
  kLoop,      // any other pair
};
template <>
struct EnumNames<PoseGraphEdgeKind> {
  static constexpr const char* kWhat = "pose graph edge kind";
  static constexpr NamedValue<PoseGraphEdgeKind> kTable[] = {
      {PoseGraphEdgeKind::kOdometry, "odometry"}, {PoseGraphEdgeKind::kLoop, "loop"}};
};

struct PoseGraphNode {
  int id = 0;  // >= 0, unique in its graph
  Eigen::Isometry3d T_world_node = Eigen::Isometry3d::Identity();
};

struct PoseGraphEdge {
  int from_id = 0;
  int to_id = 0;
  Eigen::Isometry3d T_from_to = Eigen::Isometry3d::Identity();
  // 6x6 (3D) or 3x3 (2D), in the orders given at the top of this file.
  Eigen::MatrixXd information = Eigen::MatrixXd::Identity(6, 6);

  PoseGraphEdgeKind kind() const {
    return static_cast<long long>(to_id) == static_cast<long long>(from_id) + 1
               ? PoseGraphEdgeKind::kOdometry
               : PoseGraphEdgeKind::kLoop;
  }
};

class PoseGraph {
 public:
  // `dimension` is 2 or 3, else Error (kInvalidArgument).
  explicit PoseGraph(int dimension = 3);

  int dimension() const { return dimension_; }
  // The information matrix's size for this dimension: 6 (3D) or 3 (2D).
  int information_size() const { return dimension_ == 3 ? 6 : 3; }

  // Appends a node. Error (kInvalidArgument) if id < 0 or already present. The pose is not
  // checked here (Validate()).
  void AddNode(int id, const Eigen::Isometry3d& T_world_node);
  // Appends an edge. Error (kInvalidArgument) if the information is not information_size()
  // square. Endpoints and values are checked by Validate().
  void AddEdge(const PoseGraphEdge& edge);
  // Holds node `id` fixed (gauge); it must exist when Validate() runs. Repeats are ignored.
  void AddFixedNode(int id);

  const std::vector<PoseGraphNode>& nodes() const { return nodes_; }
  const std::vector<PoseGraphEdge>& edges() const { return edges_; }
  // The ids given to AddFixedNode, in order (g2o FIX lines); may be empty.
  const std::vector<int>& fixed_ids() const { return fixed_ids_; }
  // The gauge solvers hold: fixed_ids(), or the first node's id when that is empty (empty for a
  // graph without nodes).
  std::vector<int> FixedNodeIds() const;

  // Index into nodes() of node `id`, -1 if absent. O(1).
  int NodeIndex(int id) const;
  // The node with `id`; Error (kInvalidArgument) naming the id if absent.
  const PoseGraphNode& Node(int id) const;
  // Replaces the pose of nodes()[index] (index < nodes().size(), else Error).
  void SetPose(size_t index, const Eigen::Isometry3d& T_world_node);

  // Empty when the graph is valid, else the first broken rule, e.g.
  //   "pose graph edge 12 (5 -> 7): node 7 does not exist".
  // Rules: at least one node; every pose and measurement finite with an orthonormal rotation of
  // determinant +1 (tolerance 1e-6), in 2D planar (z = 0, rotation about z); an edge joins two
  // different existing nodes; its information is finite, symmetric (to 1e-9 of its largest
  // entry) and positive definite (Cholesky succeeds); fixed ids exist; the graph is connected
  // (one piece: every node reachable from every other through edges in either direction).
  std::string Problem() const;
  // Throws Error (kInvalidArgument) with Problem() unless it is empty.
  void Validate() const;

 private:
  int dimension_;
  std::vector<PoseGraphNode> nodes_;
  std::vector<PoseGraphEdge> edges_;
  std::vector<int> fixed_ids_;
  std::unordered_map<int, int> index_of_id_;
};

// The yaw (radians, in (-pi, pi]) of a planar pose's rotation about z.
double Yaw(const Eigen::Isometry3d& T);
// The planar pose (x, y, yaw) as an Isometry3d in the plane z = 0.
Eigen::Isometry3d Planar(double x, double y, double yaw);

// The connected pieces of `graph` (edges taken in either direction), each a sorted list of node
// ids; pieces ordered by their smallest id. One entry for a connected graph.
std::vector<std::vector<int>> ConnectedPieces(const PoseGraph& graph);

}  // namespace vkslam
