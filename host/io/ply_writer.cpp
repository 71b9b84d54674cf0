#include "vkslam/host/io/ply_writer.h"

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/atomic_file.h"
#include "vkslam/host/io/ply_io_internal.h"
#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {

void WritePlyWithNormals(const std::string& path, const NormalMap& normals) {
  const size_t pixel_count =
      size_t(std::max(normals.width, 0)) * size_t(std::max(normals.height, 0));
  if (normals.points.size() != pixel_count || normals.normals.size() != pixel_count ||
      normals.valid.size() != pixel_count) {
    throw Error(Error::Category::kInvalidArgument,
                "cannot write PLY '" + path + "': a " + std::to_string(normals.width) + "x" +
                    std::to_string(normals.height) + " normal map needs " +
                    std::to_string(pixel_count) + " points, normals and valid flags; got " +
                    std::to_string(normals.points.size()) + ", " +
                    std::to_string(normals.normals.size()) + " and " +
                    std::to_string(normals.valid.size()));
  }

  // The valid pixels as an oriented cloud (curvature in the intensity slot), encoded by
  // EncodePly's encoder; the values are not checked, exactly as the map holds them.
  const size_t vertex_count =
      size_t(std::count(normals.valid.begin(), normals.valid.end(), uint8_t(1)));
  PointCloud cloud;
  cloud.points.reserve(vertex_count);
  cloud.normals.reserve(vertex_count);
  cloud.intensities.reserve(vertex_count);
  for (size_t i = 0; i < pixel_count; ++i) {
    if (normals.valid[i] != 1) continue;
    cloud.points.push_back(normals.points[i].head<3>());
    cloud.normals.push_back(normals.normals[i].head<3>());
    cloud.intensities.push_back(normals.normals[i].w());
  }
  cloud.width = int(vertex_count);
  cloud.height = 1;
  internal::PlyVertexLayout layout;
  layout.normals = true;  // all seven properties even when no pixel is valid
  layout.scalar = true;
  layout.scalar_name = "curvature";
  layout.comment = "vkslam normals: camera frame (x right, y down, z forward), metres";
  const std::vector<uint8_t> bytes =
      internal::EncodePlyVertices(cloud, PlyEncoding::kBinaryLittleEndian, layout);
  WriteFileAtomically(path, bytes.data(), bytes.size());
}

}  // namespace vkslam
