#include "vkslam/host/io/ply_writer.h"

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "vkslam/engine/error.h"

namespace vkslam {
namespace {

constexpr int kFloatsPerVertex = 7;

void AppendLittleEndian(float value, std::vector<uint8_t>* bytes) {
  uint32_t bits = 0;
  std::memcpy(&bits, &value, sizeof(bits));
  for (int shift = 0; shift < 32; shift += 8) bytes->push_back(uint8_t(bits >> shift));
}

std::string Header(size_t vertex_count) {
  return "ply\n"
         "format binary_little_endian 1.0\n"
         "comment vkslam normals: camera frame (x right, y down, z forward), metres\n"
         "element vertex " +
         std::to_string(vertex_count) +
         "\n"
         "property float x\n"
         "property float y\n"
         "property float z\n"
         "property float nx\n"
         "property float ny\n"
         "property float nz\n"
         "property float curvature\n"
         "end_header\n";
}

}  // namespace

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

  const size_t vertex_count =
      size_t(std::count(normals.valid.begin(), normals.valid.end(), uint8_t(1)));
  const std::string header = Header(vertex_count);
  std::vector<uint8_t> bytes(header.begin(), header.end());
  bytes.reserve(header.size() + vertex_count * kFloatsPerVertex * sizeof(float));
  for (size_t i = 0; i < pixel_count; ++i) {
    if (normals.valid[i] != 1) continue;
    const Eigen::Vector4f& p = normals.points[i];
    const Eigen::Vector4f& n = normals.normals[i];
    for (const float value : {p.x(), p.y(), p.z(), n.x(), n.y(), n.z(), n.w()}) {
      AppendLittleEndian(value, &bytes);
    }
  }

  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) {
    throw Error(Error::Category::kIo,
                "cannot open PLY '" + path + "' for writing: " + std::strerror(errno));
  }
  errno = 0;
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), file) == bytes.size();
  const int write_errno = errno;
  errno = 0;
  const bool closed = std::fclose(file) == 0;
  const int close_errno = errno;
  if (!written || !closed) {
    const int why = write_errno != 0 ? write_errno : close_errno;
    throw Error(Error::Category::kIo, "cannot write PLY '" + path + "': " +
                                          (why != 0 ? std::strerror(why) : "short write"));
  }
}

}  // namespace vkslam
