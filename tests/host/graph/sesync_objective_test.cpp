// The SE-Sync objective on hand-made graphs whose value is known by hand.
#include "vkslam/host/graph/sesync_objective.h"

#include <gtest/gtest.h>

#include "vkslam/engine/error.h"
#include "vkslam/tests/host/graph/graph_test_support.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

TEST(SeSyncObjective, WeightsFromTheInformationBlocks) {
  // 3D: Omega_tt = diag(1, 2, 4): tr inv = 1.75, tau = 3 / 1.75; Omega_RR = diag(10, 10, 10):
  // kappa = 3 / (2 * 0.3) = 5.
  Eigen::MatrixXd info = Eigen::MatrixXd::Zero(6, 6);
  info.diagonal() << 1, 2, 4, 10, 10, 10;
  info(0, 4) = info(4, 0) = 0.3;  // cross terms do not enter
  SeSyncWeights w = SeSyncEdgeWeights(info, 3);
  EXPECT_DOUBLE_EQ(w.tau, 3.0 / 1.75);
  EXPECT_DOUBLE_EQ(w.kappa, 5.0);
  // 2D: Omega_tt = [[2, 1], [1, 2]]: inverse trace 4/3, tau = 1.5; kappa = Omega_thth = 7.
  Eigen::MatrixXd info2(3, 3);
  info2 << 2, 1, 0.1, 1, 2, 0.2, 0.1, 0.2, 7;
  w = SeSyncEdgeWeights(info2, 2);
  EXPECT_DOUBLE_EQ(w.tau, 1.5);
  EXPECT_DOUBLE_EQ(w.kappa, 7.0);
  ExpectError([&] { SeSyncEdgeWeights(info2, 3); }, Error::Category::kInvalidArgument,
              "3x3 for dimension 3");
}

TEST(SeSyncObjective, ZeroOnExactMeasurementsAndHandComputedOtherwise) {
  const SyntheticGraph g3 = MakeRingGraph(3, 2, 8, 0.0, 0.0, 3);
  EXPECT_LT(SeSyncObjective(g3.truth), 1e-18 * 1e4 * 30);
  const SyntheticGraph g2 = MakeRingGraph(2, 2, 8, 0.0, 0.0, 3);
  EXPECT_LT(SeSyncObjective(g2.truth), 1e-18 * 1e4 * 30);

  // Two 2D nodes, one edge measuring (1, 0, 0); node 1 at (1, 2) turned by 90 degrees.
  // |R_j - R_i R~|_F^2 = |Rot(90)-I|_F^2 = 4 (2 - 2 cos 90); |t_j - t_i - t~|^2 = 4.
  PoseGraph g(2);
  g.AddNode(0, Planar(0, 0, 0));
  g.AddNode(1, Planar(1, 2, M_PI / 2));
  PoseGraphEdge e;
  e.from_id = 0;
  e.to_id = 1;
  e.T_from_to = Planar(1, 0, 0);
  e.information = Eigen::MatrixXd::Identity(3, 3);
  e.information(2, 2) = 3.0;  // kappa 3
  e.information(0, 0) = 2.0;  // tau = 2 / (1/2 + 1) = 4/3
  g.AddEdge(e);
  EXPECT_NEAR(SeSyncObjective(g), 3.0 * 4.0 + 4.0 / 3.0 * 4.0, 1e-12);

  // The same in 3D with a rotation about x by 60 degrees: |Rx(60) - I|_F^2 = 2 (2 - 2 cos 60) = 2;
  // measurement translation seen from node 0 turned by 90 degrees about z: R_i t~ = (0, 1, 0).
  PoseGraph h(3);
  h.AddNode(0, ExpSe3(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, M_PI / 2)));
  h.AddNode(1, ExpSe3(Eigen::Vector3d(0, 1, 3), Eigen::Vector3d(0, 0, M_PI / 2)));
  e.T_from_to = ExpSe3(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(M_PI / 3, 0, 0));
  e.information = Eigen::MatrixXd::Identity(6, 6) * 2.0;  // tau = 2, kappa = 1
  h.AddEdge(e);
  // R_j - R_i R~ = R_i (I - Rx(60)): norm^2 = 2. Translation error (0, 0, 3): 9.
  EXPECT_NEAR(SeSyncObjective(h), 1.0 * 2.0 + 2.0 * 9.0, 1e-12);
}

TEST(SeSyncObjective, InvalidGraphIsRefused) {
  PoseGraph g(3);
  ExpectError([&] { SeSyncObjective(g); }, Error::Category::kInvalidArgument, "has no nodes");
}

}  // namespace
}  // namespace vkslam::testing
