// The TSDF section of vkslam-bench: TsdfVolume (kernels/volume/tsdf_volume.h, CPU backend)
// beside Open3D's ScalableTSDFVolume (peers/peers_tsdf.h) on the same frames of a TUM folder at
// their ground-truth poses, same voxel size, truncation and depth range, in the same run:
// integration ms per frame (median), mesh extraction ms, vertices and triangles, memory per
// allocated block, and how close the two meshes are (each mesh's vertices, every 10th, shot
// along their normals onto the other mesh within 2 cm: median and mean distance each way and
// the fraction that found the other surface).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace vkslam {
namespace bench {

struct TsdfBenchOptions {
  std::string folder;  // TUM folder with groundtruth.txt
  bool peers = true;
  bool quick = false;  // 20 frames
};

nlohmann::json RunTsdfBench(const TsdfBenchOptions& options);

}  // namespace bench
}  // namespace vkslam
