// The one PLY vertex encoder behind EncodePly (ply_io.h) and WritePlyWithNormals (ply_writer.h).
// Not installed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vkslam/host/io/ply_io.h"
#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {
namespace internal {

// Which vertex properties are written, in EncodePly's order (ply_io.h): float x y z, then
// float nx ny nz, uchar red green blue, float <scalar_name> (filled from cloud.intensities).
struct PlyVertexLayout {
  bool normals = false;
  bool colours = false;
  bool scalar = false;
  std::string scalar_name;  // "intensity", "curvature"
  std::string comment;      // the header's "comment <comment>" line
  // Faces after the vertices ("element face <faces>", a uchar-counted uint list
  // "vertex_indices"); -1: no face element.
  int64_t faces = -1;
};

// The PLY bytes of `cloud` with `layout`. The cloud is NOT checked: callers validate it
// (EncodePly through CheckPointCloud, WritePlyWithNormals through the normal map's sizes) and
// guarantee that every attribute the layout names holds cloud.size() entries.
std::vector<uint8_t> EncodePlyVertices(const PointCloud& cloud, PlyEncoding encoding,
                                       const PlyVertexLayout& layout);

}  // namespace internal
}  // namespace vkslam
