// The SE-Sync objective (sesync_objective.h).
#include "vkslam/host/graph/sesync_objective.h"

#include <Eigen/LU>
#include <cmath>

#include "vkslam/engine/error.h"

namespace vkslam {

SeSyncWeights SeSyncEdgeWeights(const Eigen::MatrixXd& information, int dimension) {
  const int size = dimension == 3 ? 6 : 3;
  if ((dimension != 2 && dimension != 3) || information.rows() != size ||
      information.cols() != size) {
    ThrowInvalidArgument("SeSyncEdgeWeights: information is " + std::to_string(information.rows()) +
                         "x" + std::to_string(information.cols()) + " for dimension " +
                         std::to_string(dimension) + " (needs 6x6 in 3D, 3x3 in 2D)");
  }
  SeSyncWeights w;
  if (dimension == 3) {
    const Eigen::Matrix3d tt = information.topLeftCorner<3, 3>();
    const Eigen::Matrix3d rr = information.bottomRightCorner<3, 3>();
    w.tau = 3.0 / tt.inverse().trace();
    w.kappa = 3.0 / (2.0 * rr.inverse().trace());
  } else {
    const Eigen::Matrix2d tt = information.topLeftCorner<2, 2>();
    w.tau = 2.0 / tt.inverse().trace();
    w.kappa = information(2, 2);
  }
  if (!(std::isfinite(w.tau) && w.tau > 0.0 && std::isfinite(w.kappa) && w.kappa > 0.0)) {
    ThrowInvalidArgument("SeSyncEdgeWeights: information blocks are not invertible (tau = " +
                         std::to_string(w.tau) + ", kappa = " + std::to_string(w.kappa) + ")");
  }
  return w;
}

double SeSyncObjective(const PoseGraph& graph) {
  graph.Validate();
  double f = 0.0;
  for (const PoseGraphEdge& edge : graph.edges()) {
    const SeSyncWeights w = SeSyncEdgeWeights(edge.information, graph.dimension());
    const Eigen::Isometry3d& Ti = graph.Node(edge.from_id).T_world_node;
    const Eigen::Isometry3d& Tj = graph.Node(edge.to_id).T_world_node;
    const Eigen::Matrix3d Ri = Ti.linear();
    const Eigen::Matrix3d rotation_error = Tj.linear() - Ri * edge.T_from_to.linear();
    const Eigen::Vector3d translation_error =
        Tj.translation() - Ti.translation() - Ri * edge.T_from_to.translation();
    f += w.kappa * rotation_error.squaredNorm() + w.tau * translation_error.squaredNorm();
  }
  return f;
}

}  // namespace vkslam
