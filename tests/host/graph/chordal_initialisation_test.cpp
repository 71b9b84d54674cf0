// Chordal initialisation: exact on noise-free graphs with loops (2D and 3D, any gauge), and a
// good start on noisy ones.
#include "vkslam/host/graph/chordal_initialisation.h"

#include <gtest/gtest.h>

#include "vkslam/engine/error.h"
#include "vkslam/host/graph/sesync_objective.h"
#include "vkslam/tests/host/graph/graph_test_support.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

// The truth's poses replaced by `T` everywhere but at the gauge nodes.
PoseGraph Scrambled(const PoseGraph& truth, const Eigen::Isometry3d& T) {
  PoseGraph g = truth;
  const std::vector<int> fixed = truth.FixedNodeIds();
  for (size_t i = 0; i < g.nodes().size(); ++i) {
    if (std::find(fixed.begin(), fixed.end(), g.nodes()[i].id) == fixed.end()) g.SetPose(i, T);
  }
  return g;
}

void ExpectSamePoses(const PoseGraph& a, const PoseGraph& b, double angle_rad, double distance_m) {
  ASSERT_EQ(a.nodes().size(), b.nodes().size());
  for (size_t i = 0; i < a.nodes().size(); ++i) {
    const Eigen::Isometry3d &Ta = a.nodes()[i].T_world_node, &Tb = b.nodes()[i].T_world_node;
    EXPECT_LE(AngleBetween(Ta, Tb), angle_rad) << "node " << a.nodes()[i].id;
    EXPECT_LE((Ta.translation() - Tb.translation()).norm(), distance_m)
        << "node " << a.nodes()[i].id;
  }
}

TEST(ChordalInitialisation, ExactOnNoiseFreeGraphsWithLoops) {
  for (int dimension : {2, 3}) {
    SCOPED_TRACE(dimension);
    SyntheticGraph g = MakeRingGraph(dimension, 3, 12, 0.0, 0.0, 4);
    const PoseGraph scrambled = Scrambled(g.truth, Planar(3, -2, 1.0));
    EXPECT_GT(SeSyncObjective(scrambled), 1.0);
    const PoseGraph chordal = ChordalInitialisation(scrambled);
    ExpectSamePoses(chordal, g.truth, 1e-9, 1e-9);
    EXPECT_EQ(chordal.nodes()[0].T_world_node.matrix(), g.truth.nodes()[0].T_world_node.matrix());
    EXPECT_LT(SeSyncObjective(chordal), 1e-14);

    // Another gauge (two FIX nodes at their true poses) gives the same poses.
    PoseGraph fixed = g.truth;
    fixed.AddFixedNode(17);
    fixed.AddFixedNode(5);
    ExpectSamePoses(ChordalInitialisation(Scrambled(fixed, Planar(0, 0, 0))), g.truth, 1e-9, 1e-9);
  }
}

TEST(ChordalInitialisation, NoisyGraphsStartNearTheTruth) {
  for (int dimension : {2, 3}) {
    SCOPED_TRACE(dimension);
    SyntheticGraph g = MakeRingGraph(dimension, 4, 20, 0.05, 0.02, 5);
    const PoseGraph chordal = ChordalInitialisation(Scrambled(g.noisy, Planar(0, 0, 0)));
    // Noise 0.02 rad and 5 cm per edge; loops every 20 nodes bound the drift to about a
    // 10-edge random walk: 0.06 rad, at 5 m from the centre 0.3 m, so 0.1 rad and 0.8 m are
    // about 2.5 sigma. Odometry chaining of the same graph drifts further (checked).
    ExpectSamePoses(chordal, g.truth, 0.1, 0.8);
    PoseGraph chained = g.noisy;
    for (const PoseGraphEdge& e : g.noisy.edges()) {
      if (e.kind() == PoseGraphEdgeKind::kOdometry) {
        chained.SetPose(size_t(e.to_id), chained.Node(e.from_id).T_world_node * e.T_from_to);
      }
    }
    double chordal_worst = 0.0, chained_worst = 0.0;
    for (size_t i = 0; i < g.truth.nodes().size(); ++i) {
      const Eigen::Vector3d t = g.truth.nodes()[i].T_world_node.translation();
      chordal_worst =
          std::max(chordal_worst, (chordal.nodes()[i].T_world_node.translation() - t).norm());
      chained_worst =
          std::max(chained_worst, (chained.nodes()[i].T_world_node.translation() - t).norm());
    }
    EXPECT_LT(chordal_worst, chained_worst);
    for (const PoseGraphNode& node : chordal.nodes()) {
      const Eigen::Matrix3d R = node.T_world_node.linear();
      EXPECT_TRUE((R.transpose() * R).isIdentity(1e-12));
      EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
    }
  }
}

TEST(ChordalInitialisation, InvalidGraphIsRefused) {
  PoseGraph g(2);
  g.AddNode(0, Planar(0, 0, 0));
  g.AddNode(1, Planar(0, 0, 0));
  ExpectError([&] { ChordalInitialisation(g); }, Error::Category::kInvalidArgument,
              "unconnected pieces");
}

}  // namespace
}  // namespace vkslam::testing
