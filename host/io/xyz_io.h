// XYZ / PTS text reader.
// Contract common to every point-cloud reader (errors, values, limits): point_cloud_io.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {

// --- XYZ text (.xyz .txt .pts): one point per line, numbers separated by spaces, tabs or
// commas. Lines that are blank or whose first non-blank character is '#' are skipped; every
// other line must have the same number of columns, at least 3:
//   3 columns   x y z                 -> points;
//   6 columns   x y z nx ny nz        -> points and normals;
//   otherwise   x y z, further columns are counted but not parsed (e.g. PTS x y z i r g b).
// A first line holding a single non-negative integer is the PTS point count: it is skipped, and
// the number of point lines must equal it. Otherwise a first line none of whose tokens is a
// number is a column header ("x y z", "X,Y,Z,Intensity") and is skipped; only that one line.
// Columns that are taken must be numbers (std::from_chars syntax, leading '+' allowed, "nan" /
// "inf" accepted).
PointCloud ReadXyz(const std::string& path);
PointCloud ParseXyz(const uint8_t* data, size_t size, const std::string& name_for_messages);

}  // namespace vkslam
