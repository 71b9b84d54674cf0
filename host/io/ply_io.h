// PLY point clouds and meshes: readers and writer.
// Contract common to every point-cloud reader (errors, values, limits): point_cloud_io.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "vkslam/engine/enum_names.h"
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

enum class PlyEncoding { kAscii, kBinaryLittleEndian, kBinaryBigEndian };
template <>
struct EnumNames<PlyEncoding> {
  static constexpr const char* kWhat = "PLY encoding";
  static constexpr NamedValue<PlyEncoding> kTable[] = {
      {PlyEncoding::kAscii, "ascii"},
      {PlyEncoding::kBinaryLittleEndian, "binary-little-endian"},
      {PlyEncoding::kBinaryBigEndian, "binary-big-endian"}};
};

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

// Writes EncodePly(cloud, encoding) to `path`, replacing it atomically (host/io/atomic_file.h).
// Errors as EncodePly, and kIo naming the path, the step and the errno text when the file cannot
// be written; then the file that was at `path` is left untouched and no temporary remains.
void WritePly(const std::string& path, const PointCloud& cloud,
              PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);

// The bytes of `mesh` as a PLY file: its vertices as EncodePly writes a cloud, then
// "element face" with a uchar-counted uint list "vertex_indices" per triangle (what ReadPlyMesh
// reads back). Errors as EncodePly (for the vertices, whose points must be finite here), and
// kInvalidArgument for a triangle naming a vertex that does not exist.
std::vector<uint8_t> EncodePlyMesh(const TriangleMesh& mesh,
                                   PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);
// Writes EncodePlyMesh(mesh, encoding) to `path` atomically; errors as WritePly.
void WritePlyMesh(const std::string& path, const TriangleMesh& mesh,
                  PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);

}  // namespace vkslam
