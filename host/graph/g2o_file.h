// g2o pose-graph files: the text format of g2o, GTSAM, Vertigo and the SE-Sync benchmarks.
//
// One record per line, whitespace-separated; blank lines and lines starting with '#' are skipped.
//   VERTEX_SE3:QUAT id x y z qx qy qz qw           node pose T_world_node (unit quaternion, w last)
//   EDGE_SE3:QUAT i j x y z qx qy qz qw I11 I12 .. I66
//                                                  T_i_j and the 21 upper-triangular entries of
//                                                  the 6x6 information, row by row, translation
//                                                  first (pose_graph.h)
//   VERTEX_SE2 id x y theta                        planar pose, theta in radians
//   EDGE_SE2 i j dx dy dtheta I11 I12 I13 I22 I23 I33
//   FIX id [id ...]                                gauge nodes (PoseGraph::AddFixedNode)
// Ids are integers in [0, INT_MAX]. A file is 2D or 3D throughout (FIX goes with either).
//
// Files that give only edges (manhattan.g2o, CSAIL.g2o) get their nodes, in increasing id, with
// poses chained from the smallest id (at the identity) along the edges, odometry edges first:
// a node is reached through a loop edge only where no chain of odometry edges from an already
// placed node reaches it (a breadth-first search in which odometry edges cost 0 and loops 1).
//
// Errors: Error (kInvalidArgument) "g2o file '<name>' line <n>: <problem>" for an unknown tag, a
// line with too few or too many values, a value that is not a number or not finite, an id that
// is not a non-negative integer, a quaternion whose norm is not within 1e-3 of 1 (files round
// them; it is then normalised), information that is not positive definite, an edge joining a
// node to itself, a duplicate vertex, a line of the other dimension than the file's first, an
// edge or FIX naming a vertex the file does not have (when it has vertices), and a graph in
// several unconnected pieces (naming a node of the second piece and its line). A file with no
// vertex and no edge is an error, and so are chained poses that overflow to infinity
// ("g2o file '<name>': pose graph node <id>: ... (chained from the edges)"). Unreadable files
// are kIo (ReadG2o).
#pragma once

#include <string>

#include "vkslam/host/graph/pose_graph.h"

namespace vkslam {

// Parses the text of a g2o file; `name_for_messages` names it in errors (e.g. its path). The
// result passes PoseGraph::Validate(). Vertices come in file order.
PoseGraph ParseG2o(const std::string& text, const std::string& name_for_messages);

// Reads and parses the g2o file at `path` (ParseG2o); a missing or unreadable file or a directory
// is a kIo error naming the path.
PoseGraph ReadG2o(const std::string& path);

// Writes `graph` (which must pass Validate(), else kInvalidArgument and nothing is written) as
// g2o text: vertices in nodes() order, then FIX with fixed_ids() if any, then edges in order.
// Every number is printed with 17 significant digits, so ids, translations and information read
// back bit for bit; rotations go through a quaternion (3D) or an angle (2D) and read back within
// a few 1e-16 (one rounding of each conversion). Written atomically (host/io/atomic_file.h):
// on failure kIo with the system's reason and the file at `path` is left as it was.
void WriteG2o(const PoseGraph& graph, const std::string& path);

}  // namespace vkslam
