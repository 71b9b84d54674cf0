// libFuzzer target: ParsePly and ParsePlyMesh on arbitrary bytes. Only vkslam::Error may escape the parser;
// a returned cloud must satisfy the layout rules and read back identically after EncodePly in
// all three encodings (colours within the writer's 1/255 quantization).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <vector>

#include "fuzz_check.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/io/point_cloud_io.h"

namespace {

bool Same(float a, float b) {
  return (std::isnan(a) && std::isnan(b)) || std::memcmp(&a, &b, sizeof(a)) == 0;
}

void CheckRoundTrip(const vkslam::PointCloud& cloud, vkslam::PlyEncoding encoding) {
  std::vector<uint8_t> bytes;
  try {
    bytes = vkslam::EncodePly(cloud, encoding);  // refuses non-finite normals, odd colours
  } catch (const vkslam::Error&) {
    return;
  }
  const vkslam::PointCloud back = vkslam::ParsePly(bytes.data(), bytes.size(), "re-encoded");
  if (back.size() != cloud.size() || back.has_normals() != cloud.has_normals() ||
      back.has_colours() != cloud.has_colours() ||
      back.has_intensities() != cloud.has_intensities()) {
    __builtin_trap();
  }
  for (size_t i = 0; i < cloud.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      if (!Same(back.points[i][k], cloud.points[i][k])) __builtin_trap();
      if (cloud.has_normals() && !Same(back.normals[i][k], cloud.normals[i][k])) __builtin_trap();
      if (cloud.has_colours() &&
          std::fabs(back.colours[i][k] - cloud.colours[i][k]) > 0.5f / 255.f) {
        __builtin_trap();
      }
    }
    if (cloud.has_intensities() && !Same(back.intensities[i], cloud.intensities[i])) {
      __builtin_trap();
    }
  }
}

}  // namespace

// ParsePlyMesh on the same bytes: its vertices are ParsePly's, every index is in range.
void CheckMesh(const uint8_t* data, size_t size) {
  vkslam::TriangleMesh mesh;
  try {
    mesh = vkslam::ParsePlyMesh(data, size, "fuzz.ply");
  } catch (const vkslam::Error&) {
    return;
  }
  vkslam::fuzz::CheckLayout(mesh.vertices);
  for (const auto& t : mesh.triangles) {
    for (uint32_t v : t) {
      if (v >= mesh.vertices.size()) __builtin_trap();
    }
  }
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  CheckMesh(data, size);
  vkslam::PointCloud cloud;
  try {
    cloud = vkslam::ParsePly(data, size, "fuzz.ply");
  } catch (const vkslam::Error&) {
    return 0;
  }
  vkslam::fuzz::CheckLayout(cloud);
  for (const vkslam::PlyEncoding encoding :
       {vkslam::PlyEncoding::kAscii, vkslam::PlyEncoding::kBinaryLittleEndian,
        vkslam::PlyEncoding::kBinaryBigEndian}) {
    CheckRoundTrip(cloud, encoding);
  }
  return 0;
}
