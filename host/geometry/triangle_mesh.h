// vkslam::TriangleMesh — a target surface given as triangles (a PLY mesh, a triangulated depth
// image), for correspondence search by ray casting (host/geometry/mesh_raycaster.h).
//
// The vertices are a PointCloud (points in the mesh's frame and unit; normals, colours or
// intensities as the file held them, unused by the ray casts); each triangle holds three
// indices into vertices.points. Vertices that no triangle uses may be anything, NaN included
// (an organized cloud's missing points). Winding is kept as given: the ray casts hit both sides.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {

struct TriangleMesh {
  PointCloud vertices;
  std::vector<std::array<uint32_t, 3>> triangles;

  bool empty() const { return triangles.empty(); }
};

// Throws vkslam::Error (kInvalidArgument) naming `what` and the first offending triangle: no
// triangles, an index not below vertices.size(), a used vertex that is not finite or beyond
// 1e6 in a coordinate (float32 ray casts lose their precision there), or vertex attribute arrays
// of the wrong size (CheckPointCloud's layout rules).
void CheckTriangleMesh(const TriangleMesh& mesh, const std::string& what);

// The surface of an organized cloud (a depth image back-projected, an organized PCD): each
// 2 x 2 block of neighbouring pixels (u, v), (u+1, v), (u, v+1), (u+1, v+1) gives the triangles
// (u,v)-(u+1,v)-(u,v+1) and (u+1,v)-(u+1,v+1)-(u,v+1) where all three corners are finite and
// no edge is longer than max_edge_m, so depth discontinuities do not become walls. The vertices
// are the cloud as given (missing points unused). Throws kInvalidArgument when the cloud is not
// organized (height < 2) or breaks the layout rules, or max_edge_m is not finite and > 0. A
// cloud without such a block gives a mesh with no triangles.
TriangleMesh TriangulateOrganizedCloud(const PointCloud& organized, float max_edge_m);

}  // namespace vkslam
