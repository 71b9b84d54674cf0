// g2o files: round trips, every named error, chaining of edges-only files, and the benchmark
// files of data/pose_graphs with the counts of their README.
#include "vkslam/host/graph/g2o_file.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "vkslam/engine/error.h"
#include "vkslam/tests/host/graph/graph_test_support.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

bool Exists(const std::string& path) { return std::ifstream(path).good(); }

// Write then read: ids, order, kinds, fixed ids, translations and information bit for bit;
// rotations (through a quaternion or an angle) within 1e-15 per matrix entry.
void ExpectRoundTrip(const PoseGraph& graph, const std::string& file) {
  const std::string path = ::testing::TempDir() + file;
  WriteG2o(graph, path);
  const PoseGraph back = ReadG2o(path);
  ASSERT_EQ(back.dimension(), graph.dimension());
  ASSERT_EQ(back.nodes().size(), graph.nodes().size());
  ASSERT_EQ(back.edges().size(), graph.edges().size());
  EXPECT_EQ(back.fixed_ids(), graph.fixed_ids());
  for (size_t i = 0; i < graph.nodes().size(); ++i) {
    const PoseGraphNode &a = graph.nodes()[i], &b = back.nodes()[i];
    ASSERT_EQ(a.id, b.id);
    EXPECT_EQ(a.T_world_node.translation(), b.T_world_node.translation()) << "node " << a.id;
    EXPECT_LE((a.T_world_node.linear() - b.T_world_node.linear()).cwiseAbs().maxCoeff(), 1e-15)
        << "node " << a.id;
  }
  for (size_t e = 0; e < graph.edges().size(); ++e) {
    const PoseGraphEdge &a = graph.edges()[e], &b = back.edges()[e];
    ASSERT_EQ(a.from_id, b.from_id);
    ASSERT_EQ(a.to_id, b.to_id);
    EXPECT_EQ(a.kind(), b.kind());
    EXPECT_EQ(a.information, b.information) << "edge " << e;
    EXPECT_EQ(a.T_from_to.translation(), b.T_from_to.translation()) << "edge " << e;
    EXPECT_LE((a.T_from_to.linear() - b.T_from_to.linear()).cwiseAbs().maxCoeff(), 1e-15)
        << "edge " << e;
  }
}

TEST(G2oFile, RoundTrip3DKeepsTheGraph) {
  SyntheticGraph g = MakeRingGraph(3, 3, 12, 0.02, 0.01, 1);
  // A full information matrix, so every upper-triangular entry is exercised.
  PoseGraph graph(3);
  for (const PoseGraphNode& node : g.noisy.nodes()) graph.AddNode(node.id, node.T_world_node);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (PoseGraphEdge edge : g.noisy.edges()) {
    Eigen::MatrixXd A(6, 6);
    for (int k = 0; k < 36; ++k) A(k) = uniform(rng);
    edge.information = A * A.transpose() + 6.0 * Eigen::MatrixXd::Identity(6, 6);
    graph.AddEdge(edge);
  }
  graph.AddFixedNode(3);
  graph.AddFixedNode(0);
  ExpectRoundTrip(graph, "g2o_roundtrip_3d.g2o");
}

TEST(G2oFile, RoundTrip2DKeepsTheGraph) {
  SyntheticGraph g = MakeRingGraph(2, 3, 10, 0.05, 0.02, 2);
  ExpectRoundTrip(g.noisy, "g2o_roundtrip_2d.g2o");
}

TEST(G2oFile, ParsesRecordsAndSkipsCommentsAndBlankLines) {
  const PoseGraph g = ParseG2o(
      "# a comment\n\nVERTEX_SE2 0 0 0 0\r\nVERTEX_SE2 1 1 2 0.5\n"
      "EDGE_SE2 0 1 1 2 0.5 10 1 0 20 0 30\nFIX 1\n",
      "t.g2o");
  ASSERT_EQ(g.dimension(), 2);
  ASSERT_EQ(g.nodes().size(), 2u);
  EXPECT_DOUBLE_EQ(Yaw(g.Node(1).T_world_node), 0.5);
  EXPECT_EQ(g.Node(1).T_world_node.translation(), Eigen::Vector3d(1, 2, 0));
  ASSERT_EQ(g.edges().size(), 1u);
  Eigen::Matrix3d expected;
  expected << 10, 1, 0, 1, 20, 0, 0, 0, 30;
  EXPECT_EQ(Eigen::Matrix3d(g.edges()[0].information), expected);
  EXPECT_EQ(g.edges()[0].kind(), PoseGraphEdgeKind::kOdometry);
  EXPECT_EQ(g.FixedNodeIds(), std::vector<int>{1});

  const PoseGraph g3 = ParseG2o(
      "VERTEX_SE3:QUAT 4 1 2 3 0 0 0.7071068 0.7071068\nVERTEX_SE3:QUAT 9 0 0 0 0 0 0 1\n"
      "EDGE_SE3:QUAT 4 9 1 0 0 0 0 0 1 1 0 0 0 0 0 2 0 0 0 0 3 0 0 0 4 0 0 5 0 6\n",
      "t3.g2o");
  ASSERT_EQ(g3.dimension(), 3);
  EXPECT_EQ(g3.FixedNodeIds(), std::vector<int>{4});  // no FIX: the first vertex
  EXPECT_NEAR(Yaw(g3.Node(4).T_world_node), M_PI / 2, 1e-7);
  EXPECT_EQ(g3.edges()[0].kind(), PoseGraphEdgeKind::kLoop);
  EXPECT_EQ(Eigen::VectorXd(g3.edges()[0].information.diagonal()),
            (Eigen::VectorXd(6) << 1, 2, 3, 4, 5, 6).finished());
}

TEST(G2oFile, EachBadInputIsNamedWithFileAndLine) {
  const std::string v3 = "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE3:QUAT 1 1 0 0 0 0 0 1\n";
  const std::string info6 = " 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1";
  const std::string e01 = "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1" + info6 + "\n";
  const std::string v2 = "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\n";
  const struct {
    std::string text;
    std::string fragment;
  } cases[] = {
      {v3 + "VERTEX_XY 2 0 0\n", "'bad.g2o' line 3: unknown tag 'VERTEX_XY'"},
      {v3 + "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 1 0\n",
       "line 3: EDGE_SE3:QUAT needs 30 values, the line has 11"},
      {"VERTEX_SE2 0 0 0\n", "line 1: VERTEX_SE2 needs 4 values, the line has 3"},
      {"VERTEX_SE2 0 0 0 0 7\n", "line 1: VERTEX_SE2 takes 4 values; extra token '7'"},
      {v2 + "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1 x\n",
       "line 3: EDGE_SE2 takes 11 values; extra token 'x'"},
      {"VERTEX_SE2 0 0 nan 0\n", "line 1: non-finite value 'nan'"},
      {"VERTEX_SE2 0 0 1e999 0\n", "line 1: non-finite value '1e999'"},
      {"VERTEX_SE2 0 0 1,5 0\n", "line 1: '1,5' is not a number"},
      {"VERTEX_SE2 -1 0 0 0\n", "line 1: id '-1' is not an integer in [0, 2147483647]"},
      {"VERTEX_SE2 3.5 0 0 0\n", "line 1: id '3.5' is not an integer"},
      {"VERTEX_SE2 99999999999 0 0 0\n", "line 1: id '99999999999' is not an integer"},
      {"VERTEX_SE3:QUAT 0 0 0 0 0 0 0 0\n", "line 1: quaternion (qx qy qz qw) has norm 0, not 1"},
      {"VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1.1\n",
       "line 1: quaternion (qx qy qz qw) has norm 1.1, not 1"},
      {v3 + "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 -1\n",
       "line 3: information matrix is not positive definite"},
      {v2 + "EDGE_SE2 0 1 1 0 0 1 2 0 1 0 1\n",
       "line 3: information matrix is not positive definite"},
      {v3 + "EDGE_SE3:QUAT 1 1 1 0 0 0 0 0 1" + info6 + "\n",
       "line 3: edge joins node 1 to itself"},
      {v3 + "EDGE_SE3:QUAT 0 7 1 0 0 0 0 0 1" + info6 + "\n",
       "line 3: edge 0 -> 7 names vertex 7, which the file does not have"},
      {v3 + "VERTEX_SE3:QUAT 1 0 0 0 0 0 0 1\n", "line 3: duplicate vertex 1 (first on line 2)"},
      {v3 + "VERTEX_SE2 2 0 0 0\n",
       "line 3: mixed 2D and 3D: VERTEX_SE2 in a file whose line 1 is VERTEX_SE3:QUAT"},
      {v2 + "EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1" + info6 + "\n", "line 3: mixed 2D and 3D"},
      {v3 + "FIX 5\n" + e01, "line 3: FIX names vertex 5, which the file does not have"},
      {v3 + "VERTEX_SE3:QUAT 2 0 0 0 0 0 0 1\n" + e01,
       "line 3: the graph falls into 2 unconnected pieces: node 2 (this line) is not connected to "
       "node 0"},
      {"EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nEDGE_SE2 5 6 1 0 0 1 0 0 1 0 1\n",
       "line 2: the graph falls into 2 unconnected pieces: node 5"},
      {"# nothing\n\n", "'bad.g2o' has no vertex and no edge"},
      {"FIX 0\n", "has no vertex and no edge"},
      {"EDGE_SE2 0 1 1e308 0 0 1 0 0 1 0 1\nEDGE_SE2 1 2 1e308 0 0 1 0 0 1 0 1\n",
       "'bad.g2o': pose graph node 2: pose has a non-finite value (chained from the edges)"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.text);
    ExpectError([&] { ParseG2o(c.text, "bad.g2o"); }, Error::Category::kInvalidArgument,
                "g2o file " +
                    std::string(c.fragment.rfind("'bad.g2o'", 0) == 0 ? "" : "'bad.g2o' ") +
                    c.fragment);
  }
}

TEST(G2oFile, MissingFileIsAnIoError) {
  ExpectError([] { ReadG2o("/nonexistent/x.g2o"); }, Error::Category::kIo, "/nonexistent/x.g2o");
  ExpectError([] { ReadG2o(::testing::TempDir()); }, Error::Category::kIo, "is a directory");
}

TEST(G2oFile, WriteRefusesAnInvalidGraphAndKeepsTheOldFile) {
  const std::string path = ::testing::TempDir() + "g2o_keep.g2o";
  std::ofstream(path) << "old";
  PoseGraph graph(2);
  graph.AddNode(0, Eigen::Isometry3d::Identity());
  PoseGraphEdge edge;
  edge.from_id = 0;
  edge.to_id = 1;
  edge.information = Eigen::MatrixXd::Identity(3, 3);
  graph.AddEdge(edge);
  ExpectError([&] { WriteG2o(graph, path); }, Error::Category::kInvalidArgument,
              "node 1 does not exist");
  std::stringstream text;
  text << std::ifstream(path).rdbuf();
  EXPECT_EQ(text.str(), "old");
  graph.AddNode(1, Planar(1, 0, 0));
  ExpectError([&] { WriteG2o(graph, "/nonexistent/dir/x.g2o"); }, Error::Category::kIo,
              "/nonexistent/dir/x.g2o");
}

TEST(G2oFile, EdgesOnlyFilesChainOdometryFirstThenLoops) {
  // 0 -> 1 -> 2 odometry; a loop 2 -> 0 that disagrees (it must not place anything); node 7 is
  // reached only through the loop 1 -> 7, then 8 by odometry from 7; node 3 only backwards
  // through the odometry edge 3 -> 4 after 4 is reached by the loop 0 -> 4.
  const std::string info = " 1 0 0 1 0 1\n";
  const PoseGraph g = ParseG2o("EDGE_SE2 0 1 1 0 1.5707963267948966" + info + "EDGE_SE2 1 2 1 0 0" +
                                   info + "EDGE_SE2 2 0 9 9 0" + info + "EDGE_SE2 1 7 0 2 0" +
                                   info + "EDGE_SE2 7 8 3 0 0" + info + "EDGE_SE2 0 4 0 -5 0" +
                                   info + "EDGE_SE2 3 4 1 0 0" + info,
                               "chain.g2o");
  ASSERT_EQ(g.nodes().size(), 7u);
  std::vector<int> ids;
  for (const PoseGraphNode& n : g.nodes()) ids.push_back(n.id);
  EXPECT_EQ(ids, (std::vector<int>{0, 1, 2, 3, 4, 7, 8}));
  auto at = [&](int id) { return g.Node(id).T_world_node.translation(); };
  EXPECT_LT((at(0) - Eigen::Vector3d(0, 0, 0)).norm(), 1e-12);
  EXPECT_LT((at(1) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  EXPECT_LT((at(2) - Eigen::Vector3d(1, 1, 0)).norm(), 1e-12);  // node 1 faces +y
  EXPECT_LT((at(7) - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-12);
  EXPECT_LT((at(8) - Eigen::Vector3d(-1, 3, 0)).norm(), 1e-12);
  EXPECT_LT((at(4) - Eigen::Vector3d(0, -5, 0)).norm(), 1e-12);
  EXPECT_LT((at(3) - Eigen::Vector3d(-1, -5, 0)).norm(), 1e-12);
  EXPECT_NEAR(Yaw(g.Node(8).T_world_node), M_PI / 2, 1e-12);
  EXPECT_EQ(g.FixedNodeIds(), std::vector<int>{0});
}

// The README's table: dimension, poses (for edges-only files, the distinct ids), edges.
TEST(G2oFile, ReadsEveryBenchmarkFileWithTheReadmeCounts) {
  const struct {
    const char* file;
    int dimension;
    size_t poses;
    size_t edges;
  } files[] = {
      {"sphere2500.g2o", 3, 2500, 4949},
      {"parking-garage.g2o", 3, 1661, 6275},
      {"sphere_bignoise_vertex3.g2o", 3, 2200, 8647},
      {"smallGrid3D.g2o", 3, 125, 297},
      {"tinyGrid3D.g2o", 3, 9, 11},
      {"intel.g2o", 2, 1728, 2512},
      {"MIT.g2o", 2, 808, 827},
      {"manhattan.g2o", 2, 3500, 5453},
      {"CSAIL.g2o", 2, 1045, 1172},
      {"city10000.g2o", 2, 10000, 20687},
  };
  int read = 0;
  for (const auto& f : files) {
    const std::string path = PoseGraphDataPath(f.file);
    if (!Exists(path)) continue;
    SCOPED_TRACE(f.file);
    const PoseGraph g = ReadG2o(path);
    EXPECT_EQ(g.dimension(), f.dimension);
    EXPECT_EQ(g.nodes().size(), f.poses);
    EXPECT_EQ(g.edges().size(), f.edges);
    EXPECT_EQ(g.Problem(), "");
    ++read;
  }
  if (read == 0) GTEST_SKIP() << PoseGraphDataPath("") << " is not here (set VKSLAM_SHARED_DATA)";
  EXPECT_EQ(read, 10) << "some benchmark files are missing from " << PoseGraphDataPath("");
}

// A benchmark file written back and read again is the same graph (ExpectRoundTrip's terms); an
// edges-only file comes back with its chained vertices.
TEST(G2oFile, BenchmarkFilesRoundTrip) {
  int read = 0;
  for (const char* file : {"parking-garage.g2o", "CSAIL.g2o"}) {
    const std::string path = PoseGraphDataPath(file);
    if (!Exists(path)) continue;
    SCOPED_TRACE(file);
    ExpectRoundTrip(ReadG2o(path), std::string("g2o_roundtrip_") + file);
    ++read;
  }
  if (read == 0) GTEST_SKIP() << PoseGraphDataPath("") << " is not here (set VKSLAM_SHARED_DATA)";
}

}  // namespace
}  // namespace vkslam::testing
