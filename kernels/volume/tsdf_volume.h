// Voxel-block TSDF fusion: a truncated signed distance field with colour and weight, allocated in
// blocks of 8 x 8 x 8 voxels where the surface is (Niessner et al., "Real-time 3D
// reconstruction at scale using voxel hashing", 2013), fused from RGB-D frames at known poses
// (KinectFusion, Newcombe et al. 2011), and a triangle mesh extracted from its zero crossing.
//
// Frames and units: world coordinates in metres; a frame's pose is T_world_camera (camera frame
// and pixels as in kernels/core/camera.h). Voxel (i, j, k) (integers, any sign) has its centre at
// ((i, j, k) + 0.5) * voxel_size_m; block (a, b, c) holds voxels 8a .. 8a + 7 and so on.
//
// Integrate(): the blocks the frame's surface band can touch are found from 8 x 8 pixel tiles
// (each tile's valid depths, widened by the truncation, cut into slabs one block deep, each
// slab's box in world blocks: conservative, so no voxel within the band is missed) and
// allocated; then every voxel of those blocks is projected into the depth image (nearest pixel)
// and updated with the per-voxel math of shaders/common/tsdf.glsl: projective signed distance
// truncated to [-1, 1] truncations, weight +1 up to max_weight, colour averaged with the same
// weights. Deintegrate() applies the same frame with weight -1 (exact while weights stayed
// below max_weight: the default cap is high enough for a few hundred frames).
//
// ExtractMesh(): the zero crossing of the TSDF by marching tetrahedra on the voxel-centre grid
// (each cube of 8 neighbouring voxel centres split into the 6 tetrahedra around its main
// diagonal, the same split everywhere, so neighbouring cubes share their faces' triangulation and
// the mesh is closed where the field is), over cubes whose 8 voxels were all observed (weight
// > 0) and whose values are within the truncation (|tsdf| < 1: the zero crossing of truncated
// free space and of the far side is not a surface). Vertices are welded per grid edge; colours
// interpolated along the edge; normals the area-weighted mean of the faces' normals, facing free
// space (growing TSDF). Deterministic: blocks in the order of their coordinates.
//
// Memory: 20 bytes per voxel (TSDF, weight, colour as floats), 10 KiB per block; growing past
// max_blocks is an Error (kUnsupported, naming the option) and leaves the volume as it was before
// the call.
//
// Backends: the CPU backend (OpenMP over blocks). The Vulkan backend is not built yet: a volume
// on a Vulkan context throws Error (kUnsupported) saying so.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vkslam/engine/context.h"
#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/core/image.h"

namespace vkslam {

// Rejected with Error (kInvalidArgument) naming the field when outside the ranges given here.
struct TsdfOptions {
  float voxel_size_m = 0.01f;   // > 0
  float truncation_m = 0.04f;   // > 0, at least one voxel
  float depth_scale = 5000.0f;  // sensor units per metre, > 0
  float min_depth_m = 0.1f;     // depths outside [min, max] are not fused, 0 <= min < max
  float max_depth_m = 3.0f;
  float max_weight = 1000.0f;  // the weight cap, >= 1
  int64_t max_blocks = 40000;  // memory budget in blocks (10 KiB each), >= 1

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

// What a ray cast of the volume sees from a camera: per pixel (i = v * width + u), in the
// camera frame, the first zero crossing from free space to behind a surface along the pixel's
// ray between min_depth_m and max_depth_m.
struct TsdfRayCast {
  int width = 0;
  int height = 0;
  std::vector<float> depth_m;            // z of the hit, 0 where nothing was hit
  std::vector<Eigen::Vector3f> points;   // the hit (camera frame), zero where none
  std::vector<Eigen::Vector3f> normals;  // unit, facing the camera, zero where none
  std::vector<Eigen::Vector3f> colours;  // [0, 1], zero where none
};

struct TsdfMesh {
  std::vector<Eigen::Vector3f> vertices;  // world frame, metres
  std::vector<Eigen::Vector3f> normals;   // unit, per vertex
  std::vector<Eigen::Vector3f> colours;   // [0, 1], per vertex
  std::vector<std::array<uint32_t, 3>> triangles;
};

class TsdfVolume {
 public:
  static constexpr int kBlockSide = 8;
  static constexpr int kBlockVoxels = kBlockSide * kBlockSide * kBlockSide;

  // Error (kInvalidArgument) for bad options, (kUnsupported) on a Vulkan context (see above).
  TsdfVolume(Context& context, const TsdfOptions& options = {});
  ~TsdfVolume();
  TsdfVolume(TsdfVolume&&) noexcept;
  TsdfVolume& operator=(TsdfVolume&&) noexcept;

  // Fuses one frame (colour and depth of one size, depth in sensor units). Error
  // (kInvalidArgument) for images of different sizes or without pixels, bad intrinsics, or a pose
  // that is not rigid; (kUnsupported) when the frame needs more than max_blocks blocks in all.
  void Integrate(const RgbImage& rgb, const DepthImageU16& depth,
                 const PinholeIntrinsics& intrinsics, const Eigen::Isometry3d& T_world_camera);
  // Takes a frame integrated before out again (same arguments); same errors.
  void Deintegrate(const RgbImage& rgb, const DepthImageU16& depth,
                   const PinholeIntrinsics& intrinsics, const Eigen::Isometry3d& T_world_camera);

  TsdfMesh ExtractMesh() const;

  // Casts a ray through every pixel of a width x height camera with `intrinsics` at
  // T_world_camera: steps through free space (by 0.8 truncations times the TSDF, at least one
  // voxel; half a block where no block is allocated), and where the nearest voxel turns from
  // positive to negative, interpolates the crossing between the two samples from the TSDF
  // interpolated trilinearly; the normal is the trilinear TSDF's gradient (central differences,
  // two voxels each way), the colour the nearest voxel's. Starting inside or behind a surface (a
  // negative first sample) gives no hit. Error (kInvalidArgument) for a size < 1, bad
  // intrinsics or a pose that is not rigid.
  TsdfRayCast RayCast(const PinholeIntrinsics& intrinsics, int width, int height,
                      const Eigen::Isometry3d& T_world_camera) const;

  // The voxel at integer coordinates (i, j, k): false when its block is not allocated.
  bool Voxel(const Eigen::Vector3i& ijk, float* tsdf, float* weight) const;
  int64_t blocks() const;
  int64_t memory_bytes() const;
  const TsdfOptions& options() const;

  struct Impl;  // internal (tsdf_volume.cpp)

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace vkslam
