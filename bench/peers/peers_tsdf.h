// Peer TSDF fusion: Open3D's legacy open3d::pipelines::integration::ScalableTSDFVolume
// (integrate, ExtractTriangleMesh), for the TSDF section of vkslam-bench.
//
// Plain C++ as peers.h: no Eigen or Open3D type crosses this header; the implementation
// (peers_open3d_tsdf.cpp, in vkslam_bench_open3d) never sees vkslam's headers.
// Poses are T_world_camera (row-major 4x4); Open3D's Integrate takes the extrinsic
// T_camera_world, which the implementation passes.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "peers_odometry.h"  // PeerRgbdFrame, PeerMatrix4

namespace vkslam {
namespace bench {

struct Open3dTsdfOptions {
  double voxel_m = 0.01;       // voxel_length
  double sdf_trunc_m = 0.04;   // sdf_trunc
  double depth_trunc_m = 3.0;  // RGBDImage::CreateFromColorAndDepth's depth_trunc
};

struct Open3dTsdfResult {
  std::vector<double> integrate_ms;  // per frame (Integrate only; the RGBDImage is untimed)
  double extract_ms = 0.0;           // ExtractTriangleMesh
  std::vector<std::array<float, 3>> vertices;
  std::vector<std::array<float, 3>> normals;  // ComputeVertexNormals (untimed)
  std::vector<std::array<uint32_t, 3>> triangles;
  int threads = 1;
  std::string version;
  std::vector<std::pair<std::string, std::string>> settings;
};

// Throws std::invalid_argument for frames of different cameras or sizes.
Open3dTsdfResult RunOpen3dScalableTsdf(const std::vector<PeerRgbdFrame>& frames,
                                       const std::vector<PeerMatrix4>& T_world_camera,
                                       const Open3dTsdfOptions& options);

}  // namespace bench
}  // namespace vkslam
