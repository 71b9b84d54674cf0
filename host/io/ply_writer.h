// PLY export of an organized normal map as an oriented point cloud.
#pragma once

#include <string>

#include "vkslam/kernels/image/normals.h"

namespace vkslam {

// Writes `normals` to `path` (replacing it) as a binary_little_endian 1.0 PLY with one vertex
// element and seven float32 properties per vertex, in this order:
//   x y z        the camera-frame point in metres (normals.points[i].xyz; frame as in
//                kernels/core/camera.h: x right, y down, z forward)
//   nx ny nz     the unit normal, oriented toward the camera (normals.normals[i].xyz)
//   curvature    normals.normals[i].w (meaning depends on the NormalMethod; see normals.h)
// One vertex per pixel with valid[i] == 1, in row-major pixel order (i = v * width + u), so the
// output is deterministic. A map with no valid normal gives a valid PLY with zero vertices.
// Floats are written little-endian whatever the host's byte order.
//
// Throws vkslam::Error: kInvalidArgument when points, normals or valid does not hold
// width * height entries; kIo naming the path, the step and the errno text when the file cannot
// be written (host/io/atomic_file.h: the old file at `path` is kept, no temporary remains).
void WritePlyWithNormals(const std::string& path, const NormalMap& normals);

}  // namespace vkslam
