// Pose graph optimisation: the cost each weighting minimises, convergence to the truth on
// synthetic graphs, the gauge, robustness to false loop closures, the options, and sphere2500's
// published optimum.
#include "vkslam/host/graph/pose_graph_optimizer.h"

#include <gtest/gtest.h>

#include <cctype>
#include <fstream>
#include <limits>

#include "vkslam/engine/error.h"
#include "vkslam/host/graph/g2o_file.h"
#include "vkslam/host/graph/sesync_objective.h"
#include "vkslam/tests/host/graph/graph_test_support.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

// Poses from chaining the odometry edges from node 0 (what a g2o file without vertices gets).
PoseGraph ChainedOdometry(const PoseGraph& graph) {
  PoseGraph g = graph;
  for (const PoseGraphEdge& e : graph.edges()) {
    if (e.kind() != PoseGraphEdgeKind::kOdometry) continue;
    g.SetPose(size_t(g.NodeIndex(e.to_id)), g.Node(e.from_id).T_world_node * e.T_from_to);
  }
  for (size_t i = 0; i < g.nodes().size(); ++i) {
    Eigen::Isometry3d T = g.nodes()[i].T_world_node;
    T.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
    if (g.dimension() == 2) T = Planar(T.translation().x(), T.translation().y(), Yaw(T));
    g.SetPose(i, T);
  }
  return g;
}

double MaxDistance(const PoseGraph& a, const PoseGraph& b) {
  double worst = 0.0;
  for (size_t i = 0; i < a.nodes().size(); ++i) {
    worst = std::max(
        worst,
        (a.nodes()[i].T_world_node.translation() - b.nodes()[i].T_world_node.translation()).norm());
  }
  return worst;
}

double MaxAngle(const PoseGraph& a, const PoseGraph& b) {
  double worst = 0.0;
  for (size_t i = 0; i < a.nodes().size(); ++i) {
    worst = std::max(worst, AngleBetween(a.nodes()[i].T_world_node, b.nodes()[i].T_world_node));
  }
  return worst;
}

TEST(PoseGraphOptimizer, IsotropicCeresCostIsHalfTheSeSyncObjective) {
  for (int dimension : {2, 3}) {
    SCOPED_TRACE(dimension);
    const SyntheticGraph g = MakeRingGraph(dimension, 3, 15, 0.05, 0.02, 6);
    PoseGraphOptimizerOptions o;
    o.weighting = PoseGraphWeighting::kIsotropic;
    o.init = PoseGraphInit::kOdometry;
    const PoseGraph start = ChainedOdometry(g.noisy);
    const PoseGraphOptimizationResult r = OptimizePoseGraph(start, o);
    EXPECT_EQ(r.termination, PoseGraphTermination::kConverged) << r.message;
    EXPECT_NEAR(r.initial_cost, r.initial_objective / 2, 1e-12 * r.initial_objective);
    EXPECT_NEAR(r.final_cost, r.final_objective / 2, 1e-12 * r.initial_objective);
    EXPECT_EQ(r.input_objective, r.initial_objective);
    EXPECT_LT(r.final_objective, r.initial_objective);
    EXPECT_GT(r.iterations, 0);
  }
}

TEST(PoseGraphOptimizer, FullCostIsTheMahalanobisDistanceInTheMeasurementFrame) {
  // 2D: node 1 at (1, 2, 90 deg), measurement (1, 0.5, 30 deg) from node 0 at the origin.
  // Error in the measurement frame: R(30)^T ((1, 2) - (1, 0.5)) = R(-30) (0, 1.5), angle 60 deg.
  PoseGraph g(2);
  g.AddNode(0, Planar(0, 0, 0));
  g.AddNode(1, Planar(1, 2, M_PI / 2));
  PoseGraphEdge e;
  e.from_id = 0;
  e.to_id = 1;
  e.T_from_to = Planar(1, 0.5, M_PI / 6);
  e.information.resize(3, 3);
  e.information << 4, 1, 0.5, 1, 3, 0.2, 0.5, 0.2, 2;
  g.AddEdge(e);
  Eigen::Vector3d err;
  err.head<2>() = Eigen::Rotation2Dd(-M_PI / 6) * Eigen::Vector2d(0, 1.5);
  err(2) = M_PI / 3;
  PoseGraphOptimizerOptions o;
  o.init = PoseGraphInit::kOdometry;
  o.max_iterations = 0;
  PoseGraphOptimizationResult r = OptimizePoseGraph(g, o);
  EXPECT_NEAR(r.initial_cost, 0.5 * err.dot(Eigen::Matrix3d(e.information) * err), 1e-12);

  // The angle is wrapped: 350 deg of error is -10 deg.
  g.SetPose(1, Planar(1, 0.5, M_PI / 6 + 2 * M_PI - M_PI / 18));
  r = OptimizePoseGraph(g, o);
  EXPECT_NEAR(r.initial_cost, 0.5 * 2 * std::pow(M_PI / 18, 2), 1e-12);

  // 3D: a pure translation error of (0, 0, 0.5) in the measurement frame (the measurement
  // rotates by 90 deg about x, so it is (0, -0.5, 0) in node 0's frame... checked through the
  // cost): e = (R~^T (t_j - t~), 0), cost 1/2 e^T Omega e.
  PoseGraph h(3);
  h.AddNode(0, Eigen::Isometry3d::Identity());
  const Eigen::Isometry3d meas = ExpSe3(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(M_PI / 2, 0, 0));
  Eigen::Isometry3d T1 = meas;
  T1.translation() += Eigen::Vector3d(0, -0.5, 0);
  h.AddNode(1, T1);
  e.T_from_to = meas;
  e.information = Eigen::MatrixXd::Identity(6, 6);
  e.information.diagonal() << 1, 2, 3, 4, 5, 6;
  h.AddEdge(e);
  r = OptimizePoseGraph(h, o);
  const Eigen::Vector3d t_err = meas.linear().transpose() * Eigen::Vector3d(0, -0.5, 0);
  EXPECT_NEAR(r.initial_cost, 0.5 * (t_err.array().square() * Eigen::Array3d(1, 2, 3)).sum(),
              1e-12);
  EXPECT_NEAR(r.initial_cost, 0.5 * 3 * 0.25, 1e-12);  // (0, 0, 0.5) in the measurement frame
}

TEST(PoseGraphOptimizer, ConvergesToTheTruthAndHoldsTheGauge) {
  for (int dimension : {2, 3}) {
    for (PoseGraphWeighting weighting :
         {PoseGraphWeighting::kFull, PoseGraphWeighting::kIsotropic}) {
      for (PoseGraphInit init : {PoseGraphInit::kOdometry, PoseGraphInit::kChordal}) {
        SCOPED_TRACE(std::to_string(dimension) + "D " + EnumName(weighting) + " " + EnumName(init));
        const SyntheticGraph g = MakeRingGraph(dimension, 3, 20, 0.02, 0.005, 7);
        PoseGraph start = ChainedOdometry(g.noisy);
        start.AddFixedNode(0);
        PoseGraphOptimizerOptions o;
        o.weighting = weighting;
        o.init = init;
        const PoseGraphOptimizationResult r = OptimizePoseGraph(start, o);
        EXPECT_EQ(r.termination, PoseGraphTermination::kConverged) << r.message;
        EXPECT_LT(r.final_cost, r.initial_cost + 1e-12);
        // 60 nodes, loops every 20: within a few sigma of a 10-edge random walk.
        EXPECT_LT(MaxDistance(r.graph, g.truth), 0.15);
        EXPECT_LT(MaxAngle(r.graph, g.truth), 0.05);
        EXPECT_EQ(r.graph.nodes()[0].T_world_node.matrix(), start.nodes()[0].T_world_node.matrix());
        EXPECT_GE(r.build_time_s, 0.0);
        EXPECT_GE(r.solve_time_s, 0.0);
      }
    }
  }
}

TEST(PoseGraphOptimizer, LinearSolversAndThreadCountsAgree) {
  const SyntheticGraph g = MakeRingGraph(3, 3, 20, 0.02, 0.005, 8);
  PoseGraphOptimizerOptions o;
  o.weighting = PoseGraphWeighting::kIsotropic;
  o.linear_solver = PoseGraphLinearSolver::kSparseNormalCholesky;
  const PoseGraphOptimizationResult a = OptimizePoseGraph(g.noisy, o);
  o.linear_solver = PoseGraphLinearSolver::kSparseSchur;
  const PoseGraphOptimizationResult b = OptimizePoseGraph(g.noisy, o);
  o.num_threads = 2;
  const PoseGraphOptimizationResult c = OptimizePoseGraph(g.noisy, o);
  EXPECT_NEAR(b.final_objective, a.final_objective, 1e-6 * a.final_objective);
  EXPECT_NEAR(c.final_objective, a.final_objective, 1e-6 * a.final_objective);
  EXPECT_LT(MaxDistance(a.graph, b.graph), 1e-5);
  EXPECT_LT(MaxDistance(a.graph, c.graph), 1e-5);
}

// 10% of the edges are false loop closures between random nodes with random relative poses.
// Threshold: with the Cauchy loss (c = 3, full weighting, odometry init) every pose lies within
// 5 cm and 0.5 deg of the clean graph's solution (the correct edges' noise is 2 cm and 0.3 deg);
// without it the false loops pull the solution metres away.
TEST(PoseGraphOptimizer, CauchyLossOnLoopsRejectsFalseLoopClosures) {
  for (int dimension : {2, 3}) {
    SCOPED_TRACE(dimension);
    const SyntheticGraph g = MakeRingGraph(dimension, 4, 25, 0.02, 0.005, 9);
    PoseGraph corrupted = ChainedOdometry(g.noisy);
    const PoseGraph clean = corrupted;
    std::mt19937 rng(10);
    std::uniform_int_distribution<int> node(0, int(g.noisy.nodes().size()) - 1);
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    const int false_loops = int(g.noisy.edges().size()) / 9;  // 10% of the corrupted edges
    for (int k = 0; k < false_loops;) {
      PoseGraphEdge e = g.noisy.edges().back();
      e.from_id = node(rng);
      e.to_id = node(rng);
      if (std::abs(e.to_id - e.from_id) <= 1) continue;
      e.T_from_to = dimension == 3
                        ? ExpSe3(5.0 * Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng)),
                                 Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng)))
                        : Planar(5.0 * uniform(rng), 5.0 * uniform(rng), M_PI * uniform(rng));
      corrupted.AddEdge(e);
      ++k;
    }
    PoseGraphOptimizerOptions o;
    o.init = PoseGraphInit::kOdometry;
    const PoseGraphOptimizationResult reference = OptimizePoseGraph(clean, o);
    const PoseGraphOptimizationResult plain = OptimizePoseGraph(corrupted, o);
    o.loop_loss = PoseGraphLoss::kCauchy;
    const PoseGraphOptimizationResult robust = OptimizePoseGraph(corrupted, o);
    EXPECT_LT(MaxDistance(robust.graph, reference.graph), 0.05);
    EXPECT_LT(MaxAngle(robust.graph, reference.graph), 0.5 * M_PI / 180);
    EXPECT_GT(MaxDistance(plain.graph, reference.graph), 0.5) << "the false loops should matter";
  }
}

TEST(PoseGraphOptimizer, OptionsAreValidated) {
  EXPECT_EQ(PoseGraphOptimizerOptions{}.Validate(), "");
  const SyntheticGraph g = MakeRingGraph(2, 2, 5, 0.0, 0.0, 1);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const struct {
    std::function<void(PoseGraphOptimizerOptions*)> set;
    std::string message;
  } cases[] = {
      {[](auto* o) { o->max_iterations = -1; },
       "PoseGraphOptimizerOptions::max_iterations = -1 must be >= 0"},
      {[&](auto* o) { o->function_tolerance = nan; },
       "PoseGraphOptimizerOptions::function_tolerance = nan"},
      {[](auto* o) { o->loop_loss_scale = 0; }, "PoseGraphOptimizerOptions::loop_loss_scale = 0"},
      {[](auto* o) { o->num_threads = 0; }, "PoseGraphOptimizerOptions::num_threads = 0"},
      {[](auto* o) { o->weighting = PoseGraphWeighting(7); },
       "weighting = 7 is not a pose graph weighting value"},
  };
  for (const auto& c : cases) {
    PoseGraphOptimizerOptions o;
    c.set(&o);
    EXPECT_NE(o.Validate().find(c.message), std::string::npos) << o.Validate();
    ExpectError([&] { OptimizePoseGraph(g.noisy, o); }, Error::Category::kInvalidArgument,
                c.message);
  }
  ExpectError([] { OptimizePoseGraph(PoseGraph(3)); }, Error::Category::kInvalidArgument,
              "no nodes");
  EXPECT_STREQ(EnumName(PoseGraphLinearSolver::kSparseSchur), "sparse-schur");
  EXPECT_STREQ(EnumName(PoseGraphTermination::kMaxIterations), "max iterations");
}

// The benchmark graphs from chordal initialisation with the isotropic weights reach SE-Sync's
// published global optima (SE-Sync paper, Table 2, 4 significant digits; data/pose_graphs/
// README.md) within 0.1%. Each takes 0.02-1.5 s here on 2 threads.
struct PublishedOptimum {
  const char* file;
  double f_star;
};
class PoseGraphOptimizerRealGraphs : public ::testing::TestWithParam<PublishedOptimum> {};

TEST_P(PoseGraphOptimizerRealGraphs, ChordalIsotropicReachesThePublishedOptimum) {
  const std::string path = PoseGraphDataPath(GetParam().file);
  if (!std::ifstream(path).good()) GTEST_SKIP() << path << " is not here (set VKSLAM_SHARED_DATA)";
  const PoseGraph g = ReadG2o(path);
  PoseGraphOptimizerOptions o;
  o.weighting = PoseGraphWeighting::kIsotropic;
  o.num_threads = 2;
  const PoseGraphOptimizationResult r = OptimizePoseGraph(g, o);
  EXPECT_EQ(r.termination, PoseGraphTermination::kConverged) << r.message;
  EXPECT_NEAR(r.final_objective, GetParam().f_star, 1e-3 * GetParam().f_star);
  EXPECT_NEAR(r.final_cost, r.final_objective / 2, 1e-9 * r.final_objective);
  EXPECT_LT(r.final_objective, r.initial_objective);
}

INSTANTIATE_TEST_SUITE_P(SeSyncTable2, PoseGraphOptimizerRealGraphs,
                         ::testing::Values(PublishedOptimum{"sphere2500.g2o", 1.687e3},
                                           PublishedOptimum{"parking-garage.g2o", 1.263e0},
                                           PublishedOptimum{"intel.g2o", 5.235e1},
                                           PublishedOptimum{"manhattan.g2o", 6.432e3},
                                           PublishedOptimum{"CSAIL.g2o", 3.170e1},
                                           PublishedOptimum{"city10000.g2o", 6.386e2}),
                         [](const ::testing::TestParamInfo<PublishedOptimum>& info) {
                           std::string name = info.param.file;
                           name = name.substr(0, name.find('.'));
                           for (char& c : name) {
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           }
                           return name;
                         });

}  // namespace
}  // namespace vkslam::testing
