// Point-cloud files: PLY, PCD, KITTI Velodyne .bin and XYZ text readers, and a PLY writer.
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
//                     or WritePly cannot create or completely write its file.
//   kUnsupported      PCD DATA binary_compressed (LZF).
// The functions keep no state; they are safe to call from several threads at once.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "vkslam/host/geometry/triangle_mesh.h"
#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {

// --- PLY (Stanford polygon format), "format ascii | binary_little_endian | binary_big_endian
// 1.0". Header lines: "ply", "format", "comment ...", "obj_info ...", "element <name> <count>",
// "property <type> <name>", "property list <count type> <item type> <name>", "end_header".
// Types: char uchar short ushort int uint float double (and int8 uint8 int16 uint16 int32
// uint32 float32 float64). From the one "element vertex" the reader takes
//   x y z          required, scalar, any type;
//   nx ny nz       optional, all three or none, any type -> normals;
//   red green blue optional, all three or none: integer types divided by the type's largest
//                  value (uchar 255 -> 1.0), float / double as stored -> colours; alpha is
//                  skipped;
//   intensity      or scalar_intensity (case-insensitive; the first one declared), any type.
// Every other property (any type, lists included) and every other element (faces, the Stanford
// scans' range_grid lists, ...) is skipped. Elements before the vertex element are walked (their
// sizes must be consistent); elements after it are not read at all, so a file truncated inside
// its face list still gives all its vertices. ASCII bodies hold one element instance per line,
// "nan" / "inf" accepted. Vertex counts above 2^31 - 1 are refused.
PointCloud ReadPly(const std::string& path);
PointCloud ParsePly(const uint8_t* data, size_t size, const std::string& name_for_messages);

// A PLY mesh: the vertices as ReadPly reads them, and the triangles of the "element face" after
// the vertex element, from its list property "vertex_indices" (or "vertex_index"; any integer
// count and item type; other face properties are skipped). A polygon of n >= 3 vertices becomes
// the fan (v0, v_i, v_i+1), n - 2 triangles. Elements between vertex and face are walked;
// elements after the faces are not read. Errors, naming the line or byte as above: no face
// element, faces declared before the vertices, no vertex index list or one of a non-integer
// type, a face with fewer than 3 indices, an index that is negative or not below the vertex
// count, a truncated face list. Triangles may be degenerate (repeated or collinear vertices):
// the ray casts never hit them.
TriangleMesh ReadPlyMesh(const std::string& path);
TriangleMesh ParsePlyMesh(const uint8_t* data, size_t size, const std::string& name_for_messages);

// --- PCD (Point Cloud Library), v0.7 headers and older ones (VERSION .5 / 0.6, or no VERSION,
// COUNT or VIEWPOINT line: COUNT defaults to 1, HEIGHT to 1, POINTS to WIDTH * HEIGHT; when
// POINTS is given it must equal WIDTH * HEIGHT). '#' lines are comments; keywords are matched
// case-insensitively; DATA ends the header. Fields taken:
//   x y z                          required, COUNT 1, TYPE I / U (SIZE 1 2 4 8) or F (SIZE 4 8);
//   normal_x normal_y normal_z     optional, all three or none -> normals;
//   rgb or rgba                    optional, SIZE 4, packed 0x00RRGGBB (alpha byte ignored):
//                                  TYPE F is the float's bit pattern, U / I the integer ->
//                                  colours = byte / 255;
//   intensity                      optional, any numeric type.
// Any other field (padding "_", curvature, label, ...) may have any SIZE >= 1, TYPE I / U / F
// and COUNT >= 1: it is skipped (in ASCII bodies its tokens are counted, not parsed).
// DATA ascii: one point per line, sum(COUNT) tokens; blank lines are skipped; exactly POINTS
// point lines. DATA binary: POINTS records of sum(SIZE * COUNT) bytes right after the DATA
// line, little-endian, fields interleaved; bytes after the last record are ignored.
// DATA binary_compressed: the header is checked, then Error kUnsupported ("binary_compressed
// PCD (LZF) is not supported; re-save as binary"). HEIGHT > 1 gives an organized cloud (width,
// height kept; NaN points kept as NaN). VIEWPOINT is checked for 7 numbers and not applied.
PointCloud ReadPcd(const std::string& path);
PointCloud ParsePcd(const uint8_t* data, size_t size, const std::string& name_for_messages);

// --- KITTI Velodyne scans (.bin): records of four little-endian float32 x y z intensity, no
// header; points in the sensor frame in metres, intensity as recorded (KITTI: reflectance in
// [0, 1]). A size that is not a multiple of 16 bytes is an error naming the size and the byte
// where the incomplete record starts.
PointCloud ReadKittiBin(const std::string& path);
PointCloud ParseKittiBin(const uint8_t* data, size_t size, const std::string& name_for_messages);

// --- XYZ text (.xyz .txt .pts): one point per line, numbers separated by spaces, tabs or
// commas. Lines that are blank or whose first non-blank character is '#' are skipped; every
// other line must have the same number of columns, at least 3:
//   3 columns   x y z                 -> points;
//   6 columns   x y z nx ny nz        -> points and normals;
//   otherwise   x y z, further columns are counted but not parsed (e.g. PTS x y z i r g b).
// A first line holding a single non-negative integer is the PTS point count: it is skipped, and
// the number of point lines must equal it. Columns that are taken must be numbers
// (std::from_chars syntax, leading '+' allowed, "nan" / "inf" accepted).
PointCloud ReadXyz(const std::string& path);
PointCloud ParseXyz(const uint8_t* data, size_t size, const std::string& name_for_messages);

// Reads `path` with the reader its extension names (case-insensitive): .ply -> ReadPly, .pcd ->
// ReadPcd, .bin -> ReadKittiBin, .xyz .txt .pts -> ReadXyz. Any other extension, or none, is
// Error kInvalidArgument naming it and the supported list.
PointCloud ReadPointCloud(const std::string& path);

enum class PlyEncoding { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

// The bytes of `cloud` as a PLY file: one element vertex with, in this order,
//   float x y z; float nx ny nz (if normals); uchar red green blue (if colours:
//   round(c * 255), so colours that are multiples of 1/255 read back exactly); float intensity
//   (if intensities).
// ASCII floats are written in the shortest form that reads back to the same float ("nan",
// "inf" for non-finite values), so every encoding round-trips points, normals and intensities
// bit for bit through ParsePly (NaN stays NaN). The PLY has no width / height: an organized
// cloud is written in raster order and reads back unorganized (height 1).
// Throws Error kInvalidArgument when the cloud breaks the PointCloud layout rules
// (CheckPointCloud with min_points 0 and non-finite points allowed: attribute sizes, width x
// height, finite normals and intensities, colours in [0, 1]).
std::vector<uint8_t> EncodePly(const PointCloud& cloud,
                               PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);

// Writes EncodePly(cloud, encoding) to `path`, replacing it. Errors as EncodePly, and kIo naming
// the path and the errno text when the file cannot be created or written completely (a partial
// file is left in place, never deleted).
void WritePly(const std::string& path, const PointCloud& cloud,
              PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);

}  // namespace vkslam
