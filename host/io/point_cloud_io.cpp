#include "vkslam/host/io/point_cloud_io.h"

#include <cctype>
#include <string>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/point_cloud_io_internal.h"

namespace vkslam {
namespace {

std::string LowerCaseExtension(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string extension = path.substr(dot);
  for (char& c : extension) c = char(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

}  // namespace

PointCloud ReadPointCloud(const std::string& path) {
  const std::string extension = LowerCaseExtension(path);
  if (extension == ".ply") return ReadPly(path);
  if (extension == ".pcd") return ReadPcd(path);
  if (extension == ".bin") return ReadKittiBin(path);
  if (extension == ".xyz" || extension == ".txt" || extension == ".pts") return ReadXyz(path);
  throw Error(Error::Category::kInvalidArgument,
              "cannot read point cloud '" + path + "': " +
                  (extension.empty() ? std::string("it has no extension")
                                     : "unsupported extension " + internal::Quoted(extension)) +
                  " (supported: .ply, .pcd, .bin (KITTI), .xyz, .txt, .pts)");
}

}  // namespace vkslam
