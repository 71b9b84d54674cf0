// PLY meshes written by EncodePlyMesh (host/io/ply_io.h) read back by ParsePlyMesh: positions,
// normals, colours and triangles, in every encoding; a triangle naming a missing vertex is named.
#include <gtest/gtest.h>

#include "vkslam/host/io/ply_io.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

TriangleMesh Tetrahedron() {
  TriangleMesh m;
  m.vertices.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.vertices.normals = {{0, 0, -1}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  m.vertices.colours = {{0, 0, 0}, {1, 0, 0}, {0, 1.f / 255.f * 128.f, 0}, {0, 0, 1}};
  m.vertices.width = 4;
  m.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return m;
}

TEST(PlyMeshWriterTest, RoundTripsInEveryEncoding) {
  const TriangleMesh m = Tetrahedron();
  for (PlyEncoding e :
       {PlyEncoding::kAscii, PlyEncoding::kBinaryLittleEndian, PlyEncoding::kBinaryBigEndian}) {
    const std::vector<uint8_t> bytes = EncodePlyMesh(m, e);
    const TriangleMesh back = ParsePlyMesh(bytes.data(), bytes.size(), "mesh");
    EXPECT_EQ(back.triangles, m.triangles) << EnumName(e);
    EXPECT_EQ(back.vertices.points, m.vertices.points) << EnumName(e);
    EXPECT_EQ(back.vertices.normals, m.vertices.normals) << EnumName(e);
    EXPECT_EQ(back.vertices.colours, m.vertices.colours) << EnumName(e);
  }
}

TEST(PlyMeshWriterTest, ATriangleNamingAMissingVertexIsNamed) {
  TriangleMesh m = Tetrahedron();
  m.triangles.push_back({1, 2, 4});
  ExpectError([&] { EncodePlyMesh(m); }, Error::Category::kInvalidArgument,
              "triangle 4 names vertex 4 of 4");
}

}  // namespace
}  // namespace vkslam::testing
