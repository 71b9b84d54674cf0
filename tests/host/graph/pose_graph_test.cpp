// The pose graph data model: lookup, edge kinds, the gauge, and each rule of Validate().
#include "vkslam/host/graph/pose_graph.h"

#include <gtest/gtest.h>

#include <limits>

#include "vkslam/engine/error.h"
#include "vkslam/tests/host/graph/graph_test_support.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

PoseGraph Chain3(int dimension) {
  PoseGraph g(dimension);
  for (int k = 0; k < 3; ++k) g.AddNode(10 + k, Planar(k, 0, 0));
  for (int k = 0; k < 2; ++k) {
    PoseGraphEdge e;
    e.from_id = 10 + k;
    e.to_id = 11 + k;
    e.T_from_to = Planar(1, 0, 0);
    e.information = Eigen::MatrixXd::Identity(g.information_size(), g.information_size());
    g.AddEdge(e);
  }
  return g;
}

TEST(PoseGraph, LookupKindsAndGauge) {
  PoseGraph g = Chain3(3);
  EXPECT_EQ(g.Problem(), "");
  EXPECT_EQ(g.NodeIndex(11), 1);
  EXPECT_EQ(g.NodeIndex(3), -1);
  EXPECT_EQ(g.Node(12).T_world_node.translation().x(), 2.0);
  ExpectError([&] { g.Node(3); }, Error::Category::kInvalidArgument, "has no node 3");
  EXPECT_EQ(g.edges()[0].kind(), PoseGraphEdgeKind::kOdometry);
  PoseGraphEdge loop = g.edges()[0];
  std::swap(loop.from_id, loop.to_id);  // j == i - 1 is a loop
  EXPECT_EQ(loop.kind(), PoseGraphEdgeKind::kLoop);
  loop.from_id = std::numeric_limits<int>::max();
  loop.to_id = std::numeric_limits<int>::min();  // no overflow into "i + 1"
  EXPECT_EQ(loop.kind(), PoseGraphEdgeKind::kLoop);
  EXPECT_STREQ(EnumName(PoseGraphEdgeKind::kLoop), "loop");
  EXPECT_EQ(g.FixedNodeIds(), std::vector<int>{10});
  g.AddFixedNode(12);
  g.AddFixedNode(12);
  EXPECT_EQ(g.FixedNodeIds(), std::vector<int>{12});
  g.SetPose(2, Planar(5, 0, 0));
  EXPECT_EQ(g.Node(12).T_world_node.translation().x(), 5.0);
  ExpectError([&] { g.SetPose(3, Planar(0, 0, 0)); }, Error::Category::kInvalidArgument, "index 3");
}

TEST(PoseGraph, BuildingRejectsWhatWouldMakeItInconsistent) {
  ExpectError([] { PoseGraph(4); }, Error::Category::kInvalidArgument,
              "dimension = 4 must be 2 or 3");
  PoseGraph g(2);
  g.AddNode(0, Planar(0, 0, 0));
  ExpectError([&] { g.AddNode(0, Planar(0, 0, 0)); }, Error::Category::kInvalidArgument,
              "node 0 is already present");
  ExpectError([&] { g.AddNode(-2, Planar(0, 0, 0)); }, Error::Category::kInvalidArgument,
              "id -2 must be >= 0");
  PoseGraphEdge e;  // 6x6 information in a 2D graph
  ExpectError([&] { g.AddEdge(e); }, Error::Category::kInvalidArgument,
              "information is 6x6, a 2D graph needs 3x3");
}

TEST(PoseGraph, ValidateNamesEachBrokenRule) {
  EXPECT_EQ(PoseGraph(3).Problem(), "pose graph has no nodes");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    std::function<void(PoseGraph*)> breakit;
    std::string fragment;
  };
  const std::vector<Case> cases = {
      {[](PoseGraph* g) { g->AddNode(20, Planar(0, 0, 0)); },
       "pose graph falls into 2 unconnected pieces: node 20 is not connected to node 10"},
      {[&](PoseGraph* g) {
         Eigen::Isometry3d T = Planar(0, 0, 0);
         T.translation().x() = nan;
         g->SetPose(1, T);
       },
       "pose graph node 11: pose has a non-finite value"},
      {[](PoseGraph* g) {
         Eigen::Isometry3d T = Planar(0, 0, 0);
         T.linear() *= 1.1;
         g->SetPose(0, T);
       },
       "pose graph node 10: pose rotation is not orthonormal"},
      {[](PoseGraph* g) {
         PoseGraphEdge e = g->edges()[0];
         e.to_id = 99;
         g->AddEdge(e);
       },
       "pose graph edge 2 (10 -> 99): node 99 does not exist"},
      {[](PoseGraph* g) {
         PoseGraphEdge e = g->edges()[0];
         e.to_id = 10;
         g->AddEdge(e);
       },
       "pose graph edge 2 (10 -> 10): joins a node to itself"},
      {[](PoseGraph* g) {
         PoseGraphEdge e = g->edges()[0];
         e.information(0, 1) = 0.5;
         g->AddEdge(e);
       },
       "pose graph edge 2 (10 -> 11): information is not symmetric"},
      {[](PoseGraph* g) {
         PoseGraphEdge e = g->edges()[0];
         e.information(2, 2) = 0.0;
         g->AddEdge(e);
       },
       "pose graph edge 2 (10 -> 11): information is not positive definite"},
      {[&](PoseGraph* g) {
         PoseGraphEdge e = g->edges()[0];
         e.information(1, 1) = nan;
         g->AddEdge(e);
       },
       "information has a non-finite value"},
      {[&](PoseGraph* g) {
         PoseGraphEdge e = g->edges()[0];
         e.T_from_to.translation().y() = std::numeric_limits<double>::infinity();
         g->AddEdge(e);
       },
       "pose graph edge 2 (10 -> 11): measurement has a non-finite value"},
      {[](PoseGraph* g) { g->AddFixedNode(7); }, "pose graph fixed node 7 does not exist"},
  };
  for (int dimension : {2, 3}) {
    for (const Case& c : cases) {
      PoseGraph g = Chain3(dimension);
      c.breakit(&g);
      EXPECT_NE(g.Problem().find(c.fragment), std::string::npos)
          << dimension << "D: '" << g.Problem() << "' should contain '" << c.fragment << "'";
      ExpectError([&] { g.Validate(); }, Error::Category::kInvalidArgument, c.fragment);
    }
  }
  // 2D graphs are planar.
  PoseGraph g = Chain3(2);
  g.SetPose(1, ExpSe3(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0.1, 0, 0)));
  EXPECT_NE(g.Problem().find("node 11: pose is not planar"), std::string::npos) << g.Problem();
  g = Chain3(2);
  g.SetPose(1, ExpSe3(Eigen::Vector3d(1, 0, 0.5), Eigen::Vector3d::Zero()));
  EXPECT_NE(g.Problem().find("node 11: pose is not planar"), std::string::npos) << g.Problem();
}

TEST(PoseGraph, ConnectedPiecesAreSortedByTheirSmallestId) {
  PoseGraph g = Chain3(3);
  g.AddNode(3, Planar(0, 0, 0));
  g.AddNode(2, Planar(0, 0, 0));
  PoseGraphEdge e = g.edges()[0];
  e.from_id = 3;
  e.to_id = 2;
  g.AddEdge(e);
  g.AddNode(50, Planar(0, 0, 0));
  EXPECT_EQ(ConnectedPieces(g), (std::vector<std::vector<int>>{{2, 3}, {10, 11, 12}, {50}}));
}

}  // namespace
}  // namespace vkslam::testing
