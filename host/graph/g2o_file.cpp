// g2o pose-graph files (g2o_file.h).
#include "vkslam/host/graph/g2o_file.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <limits>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/atomic_file.h"
#include "vkslam/host/io/read_file_internal.h"

namespace vkslam {
namespace {

constexpr double kQuaternionNormTolerance = 1e-3;

[[noreturn]] void Malformed(const std::string& name, int line, const std::string& why) {
  throw Error(Error::Category::kInvalidArgument,
              "g2o file '" + name + "' line " + std::to_string(line) + ": " + why);
}

struct Tag {
  const char* name;
  int dimension;  // 2, 3, or 0 for FIX
  int ids;        // leading integer ids
  int values;     // numbers after the ids (-1: any count of further ids, FIX)
};
constexpr Tag kTags[] = {{"VERTEX_SE3:QUAT", 3, 1, 7},
                         {"EDGE_SE3:QUAT", 3, 2, 7 + 21},
                         {"VERTEX_SE2", 2, 1, 3},
                         {"EDGE_SE2", 2, 2, 3 + 6},
                         {"FIX", 0, 1, -1}};

// What one line holds once its tokens are converted.
class LineReader {
 public:
  LineReader(const std::string& name, int line, std::vector<std::string_view> tokens)
      : name_(name), line_(line), tokens_(std::move(tokens)) {}

  int Id(size_t k) const {
    const std::string token(tokens_[k]);
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(token.c_str(), &end, 10);
    if (end != token.c_str() + token.size() || token.empty() || errno != 0 || v < 0 ||
        v > INT_MAX) {
      Malformed(name_, line_,
                "id '" + token + "' is not an integer in [0, " + std::to_string(INT_MAX) + "]");
    }
    return int(v);
  }

  double Number(size_t k) const {
    const std::string token(tokens_[k]);
    char* end = nullptr;
    const double v = std::strtod(token.c_str(), &end);  // also reads nan and inf
    if (token.empty() || end != token.c_str() + token.size()) {
      Malformed(name_, line_, "'" + token + "' is not a number");
    }
    if (!std::isfinite(v)) Malformed(name_, line_, "non-finite value '" + token + "'");
    return v;
  }

  // Rotation of the unit quaternion (qx qy qz qw) at tokens k..k+3.
  Eigen::Matrix3d Quaternion(size_t k) const {
    Eigen::Quaterniond q(Number(k + 3), Number(k), Number(k + 1), Number(k + 2));
    const double norm = q.norm();
    if (!(std::abs(norm - 1.0) <= kQuaternionNormTolerance)) {
      char text[64];
      std::snprintf(text, sizeof(text), "%.6g", norm);
      Malformed(
          name_, line_,
          std::string("quaternion (qx qy qz qw) has norm ") + text + ", not 1 (tolerance 1e-3)");
    }
    return q.normalized().toRotationMatrix();
  }

  // The n x n symmetric information from its upper triangle at tokens k.., row by row.
  Eigen::MatrixXd Information(size_t k, int n) const {
    Eigen::MatrixXd information(n, n);
    for (int r = 0; r < n; ++r) {
      for (int c = r; c < n; ++c) information(r, c) = information(c, r) = Number(k++);
    }
    Eigen::LLT<Eigen::MatrixXd> llt(information);
    if (llt.info() != Eigen::Success ||
        !(llt.matrixL().toDenseMatrix().diagonal().minCoeff() > 0.0)) {
      Malformed(name_, line_, "information matrix is not positive definite");
    }
    return information;
  }

  size_t size() const { return tokens_.size(); }

 private:
  const std::string& name_;
  int line_;
  std::vector<std::string_view> tokens_;
};

std::vector<std::string_view> Split(std::string_view line) {
  std::vector<std::string_view> tokens;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    const size_t start = i;
    while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

struct ParsedEdge {
  PoseGraphEdge edge;
  int line;
};

// Poses for an edges-only file (g2o_file.h): a 0-1 breadth-first search from the smallest id,
// odometry edges costing 0 and loops 1, each node placed from the node it was reached from.
void ChainPoses(const std::vector<ParsedEdge>& edges, PoseGraph* graph) {
  const size_t n = graph->nodes().size();
  struct Link {
    int to;    // node index
    int edge;  // index into edges
    bool forward;
  };
  std::vector<std::vector<Link>> links(n);
  for (size_t e = 0; e < edges.size(); ++e) {
    const int a = graph->NodeIndex(edges[e].edge.from_id),
              b = graph->NodeIndex(edges[e].edge.to_id);
    links[size_t(a)].push_back({b, int(e), true});
    links[size_t(b)].push_back({a, int(e), false});
  }
  const int kUnreached = std::numeric_limits<int>::max();
  std::vector<int> cost(n, kUnreached), parent_edge(n, -1), parent(n, -1);
  std::vector<char> placed(n, 0);
  std::deque<int> queue;
  cost[0] = 0;  // nodes are in increasing id: index 0 is the smallest
  queue.push_back(0);
  std::vector<Eigen::Isometry3d> poses(n, Eigen::Isometry3d::Identity());
  while (!queue.empty()) {
    const int i = queue.front();
    queue.pop_front();
    if (placed[size_t(i)]) continue;
    placed[size_t(i)] = 1;
    if (parent[size_t(i)] >= 0) {
      const ParsedEdge& via = edges[size_t(parent_edge[size_t(i)])];
      const Eigen::Isometry3d& T_world_parent = poses[size_t(parent[size_t(i)])];
      const bool forward = via.edge.to_id == graph->nodes()[size_t(i)].id &&
                           via.edge.from_id == graph->nodes()[size_t(parent[size_t(i)])].id;
      poses[size_t(i)] = forward ? T_world_parent * via.edge.T_from_to
                                 : T_world_parent * via.edge.T_from_to.inverse();
    }
    for (const Link& link : links[size_t(i)]) {
      const bool odometry = edges[size_t(link.edge)].edge.kind() == PoseGraphEdgeKind::kOdometry;
      const int c = cost[size_t(i)] + (odometry ? 0 : 1);
      if (placed[size_t(link.to)] || c >= cost[size_t(link.to)]) continue;
      cost[size_t(link.to)] = c;
      parent[size_t(link.to)] = i;
      parent_edge[size_t(link.to)] = link.edge;
      if (odometry) {
        queue.push_front(link.to);
      } else {
        queue.push_back(link.to);
      }
    }
  }
  for (size_t i = 0; i < n; ++i) {
    // Re-orthonormalise: a long chain of products drifts from SO(3) by rounding.
    Eigen::Isometry3d T = poses[i];
    T.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
    if (graph->dimension() == 2) T = Planar(T.translation().x(), T.translation().y(), Yaw(T));
    graph->SetPose(i, T);
  }
}

}  // namespace

PoseGraph ParseG2o(const std::string& text, const std::string& name_for_messages) {
  const std::string& name = name_for_messages;
  int dimension = 0;
  int dimension_line = 0;
  const char* dimension_tag = "";
  struct ParsedVertex {
    int id;
    Eigen::Isometry3d T_world_node;
    int line;
  };
  std::vector<ParsedVertex> vertices;
  std::unordered_map<int, int> vertex_line;
  std::vector<ParsedEdge> edges;
  std::vector<std::pair<int, int>> fixed;  // id, line

  const std::string_view all(text);
  size_t start = 0;
  for (int line = 1; start < all.size(); ++line) {
    size_t end = all.find('\n', start);
    if (end == std::string_view::npos) end = all.size();
    const std::string_view content = all.substr(start, end - start);
    start = end + 1;
    std::vector<std::string_view> tokens = Split(content);
    if (tokens.empty() || tokens[0].front() == '#') continue;
    const Tag* tag = nullptr;
    for (const Tag& t : kTags) {
      if (tokens[0] == t.name) tag = &t;
    }
    if (tag == nullptr) {
      Malformed(name, line,
                "unknown tag '" + std::string(tokens[0]) +
                    "' (known: VERTEX_SE3:QUAT, EDGE_SE3:QUAT, VERTEX_SE2, EDGE_SE2, FIX)");
    }
    const size_t expected = 1 + size_t(tag->ids) + size_t(std::max(tag->values, 0));
    if (tokens.size() < expected) {
      Malformed(name, line,
                std::string(tag->name) + " needs " + std::to_string(expected - 1) +
                    " values, the line has " + std::to_string(tokens.size() - 1));
    }
    if (tag->values >= 0 && tokens.size() > expected) {
      Malformed(name, line,
                std::string(tag->name) + " takes " + std::to_string(expected - 1) +
                    " values; extra token '" + std::string(tokens[expected]) + "'");
    }
    if (tag->dimension != 0) {
      if (dimension == 0) {
        dimension = tag->dimension;
        dimension_line = line;
        dimension_tag = tag->name;
      } else if (tag->dimension != dimension) {
        Malformed(name, line,
                  "mixed 2D and 3D: " + std::string(tag->name) + " in a file whose line " +
                      std::to_string(dimension_line) + " is " + dimension_tag);
      }
    }
    const LineReader reader(name, line, std::move(tokens));
    const std::string_view tag_name(tag->name);
    if (tag_name == "FIX") {
      for (size_t k = 1; k < reader.size(); ++k) fixed.emplace_back(reader.Id(k), line);
    } else if (tag_name.rfind("VERTEX", 0) == 0) {
      const int id = reader.Id(1);
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      if (tag->dimension == 3) {
        T.translation() = Eigen::Vector3d(reader.Number(2), reader.Number(3), reader.Number(4));
        T.linear() = reader.Quaternion(5);
      } else {
        T = Planar(reader.Number(2), reader.Number(3), reader.Number(4));
      }
      const auto [it, added] = vertex_line.emplace(id, line);
      if (!added) {
        Malformed(name, line,
                  "duplicate vertex " + std::to_string(id) + " (first on line " +
                      std::to_string(it->second) + ")");
      }
      vertices.push_back({id, T, line});
    } else {
      PoseGraphEdge edge;
      edge.from_id = reader.Id(1);
      edge.to_id = reader.Id(2);
      if (tag->dimension == 3) {
        edge.T_from_to.translation() =
            Eigen::Vector3d(reader.Number(3), reader.Number(4), reader.Number(5));
        edge.T_from_to.linear() = reader.Quaternion(6);
        edge.information = reader.Information(10, 6);
      } else {
        edge.T_from_to = Planar(reader.Number(3), reader.Number(4), reader.Number(5));
        edge.information = reader.Information(6, 3);
      }
      if (edge.from_id == edge.to_id) {
        Malformed(name, line, "edge joins node " + std::to_string(edge.from_id) + " to itself");
      }
      edges.push_back({edge, line});
    }
  }
  if (dimension == 0) {
    throw Error(Error::Category::kInvalidArgument,
                "g2o file '" + name + "' has no vertex and no edge");
  }

  PoseGraph graph(dimension);
  const bool chained = vertices.empty();
  if (chained) {
    std::vector<int> ids;
    for (const ParsedEdge& e : edges) {
      for (int id : {e.edge.from_id, e.edge.to_id}) {
        if (vertex_line.emplace(id, e.line).second) ids.push_back(id);
      }
    }
    std::sort(ids.begin(), ids.end());
    for (int id : ids) graph.AddNode(id, Eigen::Isometry3d::Identity());
  } else {
    for (const ParsedVertex& v : vertices) graph.AddNode(v.id, v.T_world_node);
    for (const ParsedEdge& e : edges) {
      for (int id : {e.edge.from_id, e.edge.to_id}) {
        if (graph.NodeIndex(id) < 0) {
          Malformed(name, e.line,
                    "edge " + std::to_string(e.edge.from_id) + " -> " +
                        std::to_string(e.edge.to_id) + " names vertex " + std::to_string(id) +
                        ", which the file does not have");
        }
      }
    }
  }
  for (const ParsedEdge& e : edges) graph.AddEdge(e.edge);
  for (const auto& [id, line] : fixed) {
    if (graph.NodeIndex(id) < 0) {
      Malformed(name, line,
                "FIX names vertex " + std::to_string(id) + ", which the file does not have");
    }
    graph.AddFixedNode(id);
  }
  const std::vector<std::vector<int>> pieces = ConnectedPieces(graph);
  if (pieces.size() > 1) {
    const int id = pieces[1].front();
    Malformed(name, vertex_line.at(id),
              "the graph falls into " + std::to_string(pieces.size()) +
                  " unconnected pieces: node " + std::to_string(id) +
                  " (this line) is not connected to node " + std::to_string(pieces[0].front()));
  }
  if (chained) ChainPoses(edges, &graph);
  // The checks above cover Validate()'s rules except poses chained out of range (products of
  // huge measurements overflow to infinity).
  const std::string problem = graph.Problem();
  if (!problem.empty()) {
    throw Error(
        Error::Category::kInvalidArgument,
        "g2o file '" + name + "': " + problem + (chained ? " (chained from the edges)" : ""));
  }
  return graph;
}

PoseGraph ReadG2o(const std::string& path) {
  const std::vector<uint8_t> bytes = internal::ReadFileBytes(path, "g2o file");
  return ParseG2o(std::string(bytes.begin(), bytes.end()), path);
}

void WriteG2o(const PoseGraph& graph, const std::string& path) {
  graph.Validate();
  const bool three_d = graph.dimension() == 3;
  WriteFileAtomically(path, [&](std::ostream& out) {
    char buffer[64];
    auto put = [&](double v) {
      std::snprintf(buffer, sizeof(buffer), " %.17g", v);
      out << buffer;
    };
    // x y z qx qy qz qw (3D) or x y theta (2D), as the vertex and edge lines give a pose.
    auto put_pose = [&](const Eigen::Isometry3d& T) {
      put(T.translation().x());
      put(T.translation().y());
      if (three_d) {
        put(T.translation().z());
        const Eigen::Quaterniond q(T.linear());
        for (int k = 0; k < 4; ++k) put(q.coeffs()[k]);
      } else {
        put(Yaw(T));
      }
    };
    for (const PoseGraphNode& node : graph.nodes()) {
      const Eigen::Isometry3d& T = node.T_world_node;
      out << (three_d ? "VERTEX_SE3:QUAT " : "VERTEX_SE2 ") << node.id;
      put_pose(T);
      out << '\n';
    }
    if (!graph.fixed_ids().empty()) {
      out << "FIX";
      for (int id : graph.fixed_ids()) out << ' ' << id;
      out << '\n';
    }
    for (const PoseGraphEdge& edge : graph.edges()) {
      const Eigen::Isometry3d& T = edge.T_from_to;
      out << (three_d ? "EDGE_SE3:QUAT " : "EDGE_SE2 ") << edge.from_id << ' ' << edge.to_id;
      put_pose(T);
      const int n = graph.information_size();
      for (int r = 0; r < n; ++r) {
        for (int c = r; c < n; ++c) put(edge.information(r, c));
      }
      out << '\n';
    }
  });
}

}  // namespace vkslam
