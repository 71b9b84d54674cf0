// Open3D ScalableTSDFVolume for the TSDF section (peers_tsdf.h).
#include <open3d/Open3DConfig.h>
#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/pipelines/integration/ScalableTSDFVolume.h>
#include <open3d/utility/Parallel.h>

#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>

#include "peer_matrix.h"
#include "peers_common.h"
#include "peers_tsdf.h"

namespace vkslam {
namespace bench {

Open3dTsdfResult RunOpen3dScalableTsdf(const std::vector<PeerRgbdFrame>& frames,
                                       const std::vector<PeerMatrix4>& T_world_camera,
                                       const Open3dTsdfOptions& o) {
  if (frames.empty() || frames.size() != T_world_camera.size()) {
    throw std::invalid_argument("Open3D TSDF peer: no frames, or not one pose per frame");
  }
  const PeerRgbdFrame& first = frames.front();
  const open3d::camera::PinholeCameraIntrinsic intrinsic(first.width, first.height, first.fx,
                                                         first.fy, first.cx, first.cy);
  open3d::pipelines::integration::ScalableTSDFVolume volume(
      o.voxel_m, o.sdf_trunc_m, open3d::pipelines::integration::TSDFVolumeColorType::RGB8);
  Open3dTsdfResult result;
  for (size_t i = 0; i < frames.size(); ++i) {
    const PeerRgbdFrame& f = frames[i];
    if (f.width != first.width || f.height != first.height || f.fx != first.fx ||
        f.depth_scale != first.depth_scale || f.rgb == nullptr || f.depth == nullptr) {
      throw std::invalid_argument("Open3D TSDF peer: frames differ in camera or size");
    }
    const size_t n = size_t(f.width) * size_t(f.height);
    open3d::geometry::Image color, depth;
    color.Prepare(f.width, f.height, 3, 1);
    std::memcpy(color.data_.data(), f.rgb, 3 * n);
    depth.Prepare(f.width, f.height, 1, 2);
    std::memcpy(depth.data_.data(), f.depth, n * sizeof(uint16_t));
    const auto rgbd = open3d::geometry::RGBDImage::CreateFromColorAndDepth(
        color, depth, f.depth_scale, o.depth_trunc_m, /*convert_rgb_to_intensity=*/false);
    const Eigen::Matrix4d extrinsic = peers::FromRowMajor(T_world_camera[i]).inverse();
    const auto start = peers::Clock::now();
    volume.Integrate(*rgbd, intrinsic, extrinsic);
    result.integrate_ms.push_back(peers::Ms(start, peers::Clock::now()));
  }
  const auto start = peers::Clock::now();
  const std::shared_ptr<open3d::geometry::TriangleMesh> mesh = volume.ExtractTriangleMesh();
  result.extract_ms = peers::Ms(start, peers::Clock::now());
  mesh->ComputeVertexNormals();
  for (const Eigen::Vector3d& v : mesh->vertices_)
    result.vertices.push_back({float(v.x()), float(v.y()), float(v.z())});
  for (const Eigen::Vector3d& v : mesh->vertex_normals_)
    result.normals.push_back({float(v.x()), float(v.y()), float(v.z())});
  for (const Eigen::Vector3i& t : mesh->triangles_) {
    result.triangles.push_back({uint32_t(t.x()), uint32_t(t.y()), uint32_t(t.z())});
  }
  result.threads = open3d::utility::EstimateMaxThreads();
  result.version = OPEN3D_VERSION;
  result.settings = {
      {"call",
       "pipelines::integration::ScalableTSDFVolume (legacy), Integrate, ExtractTriangleMesh"},
      {"voxel_length", std::to_string(o.voxel_m)},
      {"sdf_trunc", std::to_string(o.sdf_trunc_m)},
      {"color_type", "RGB8"},
      {"rgbd", "CreateFromColorAndDepth(depth_scale, depth_trunc " +
                   std::to_string(o.depth_trunc_m) + ", convert_rgb_to_intensity false)"},
  };
  return result;
}

}  // namespace bench
}  // namespace vkslam
