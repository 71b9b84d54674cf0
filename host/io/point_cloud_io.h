// Point-cloud files: PLY, PCD, KITTI Velodyne .bin and XYZ text readers, and a PLY writer.
// One header per format (ply_io.h, pcd_io.h, kitti_bin_io.h, xyz_io.h), all included here; this
// header states what they have in common and declares ReadPointCloud.
//
// Every reader has a file form (ReadPly(path)) and a from-memory form (ParsePly(data, size,
// name)); the file form reads the whole file and calls the memory form with the path as the
// name. Readers return a vkslam::PointCloud (kernels/core/point_cloud.h): points in the file's unit
// and frame, untouched (no viewpoint or sensor pose is applied); attributes the file does not
// hold stay empty. Unorganized clouds have height 1 and width = size(); only an organized PCD
// (HEIGHT > 1) gives height > 1.
//
// Values are kept as the file stores them, converted to float32: integer coordinates exactly
// up to 2^24, double coordinates rounded to nearest (beyond float range: +-inf, below: 0).
// Non-finite coordinates are KEPT (NaN x y z = missing point, as organized PCDs store it): the
// kernels reject them later through CheckPointCloud. Readers do not validate normals (unit
// length) or colour range either; they never crash, hang, allocate more than a small multiple of
// the input size, or read outside [data, data + size) on any input (fuzzed: tests/fuzz,
// tools/fuzz.sh).
//
// Errors (vkslam::Error), every message starting with the format and the name, e.g.
//   "PLY 'scan.ply', line 7: unknown property type 'flaot' (expected one of char uchar ...)"
//   "PLY 'scan.ply', byte 2179: expected 120 bytes of vertex data for 10 vertices at byte
//    2179, file ends at byte 2150"
//   kInvalidArgument  malformed content. The message names the LINE (1-based; headers and text
//                     bodies) or the BYTE OFFSET (0-based; binary bodies) where it went wrong
//                     and what was expected: bad magic or header keyword, unknown type, missing
//                     x / y / z, a count that does not match (values on a line, SIZE / TYPE /
//                     COUNT entries, WIDTH x HEIGHT vs POINTS), a non-numeric or out-of-range
//                     token, a truncated body, or a declared point count larger than the rest
//                     of the file could hold (checked before anything is allocated).
//   kIo               the file cannot be opened or read (the path and the errno text are named),
//                     the path is a directory ("PLY file 'in/' is a directory"), or WritePly
//                     cannot write its file (host/io/atomic_file.h: the old file is kept).
//   kUnsupported      PCD DATA binary_compressed (LZF).
// The functions keep no state; they are safe to call from several threads at once.
#pragma once

#include <string>

#include "vkslam/host/io/kitti_bin_io.h"
#include "vkslam/host/io/pcd_io.h"
#include "vkslam/host/io/ply_io.h"
#include "vkslam/host/io/xyz_io.h"
#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {

// Reads `path` with the reader its extension names (case-insensitive): .ply -> ReadPly, .pcd ->
// ReadPcd, .bin -> ReadKittiBin, .xyz .txt .pts -> ReadXyz. Any other extension, or none, is
// Error kInvalidArgument naming it and the supported list.
PointCloud ReadPointCloud(const std::string& path);

}  // namespace vkslam
