// Internal: the two implementations behind ComputeNormals, called by kernels/image/normals.cpp
// after it validated the inputs. Both fill a NormalMap already sized to width x height.
#pragma once

#include <cstddef>

#include "vkslam/engine/vulkan/command_stream.h"
#include "vkslam/engine/vulkan/vulkan_device.h"
#include "vkslam/kernels/image/normals.h"
#include "vkslam/shaders/common/glsl_cpp.h"

namespace vkslam {
namespace shader {
#include "vkslam/shaders/common/depth_layout.h"
#include "vkslam/shaders/common/normals_layout.h"
}  // namespace shader
namespace internal {

// The caller's depth, not yet converted: uint16 sensor units or float metres.
struct RawDepth {
  const void* data = nullptr;
  bool is_float = false;
  int width = 0;
  int height = 0;
};

// ComputeNormals' inputs, validated (throws kInvalidArgument as ComputeNormals does), as the
// shaders' push constants; cells points into the mask's image (null without a mask).
struct PreparedNormals {
  shader::NormalsPush push{};
  shader::NormalsCellPush mask{};
  const uint8_t* cells = nullptr;
};
PreparedNormals PrepareNormals(const RawDepth& raw, const PinholeIntrinsics& k,
                               const NormalOptions& o, const NormalCellMask* cell_mask);

// cells: the NormalCellMask's cells (uint8, raster order) when mask.cells.x = 1, else unused.
void ComputeNormalsCpu(const RawDepth& depth, const shader::NormalsPush& push,
                       const shader::NormalsCellPush& mask, const uint8_t* cells,
                       NormalMethod method, int threads, NormalMap* out);
void ComputeNormalsVulkan(engine::VulkanDevice& device, const RawDepth& depth,
                          const shader::NormalsPush& push, const shader::NormalsCellPush& mask,
                          const uint8_t* cells, NormalMethod method, NormalMap* out);

// The CPU twin one row at a time, for callers that use each row at once instead of keeping a
// NormalMap: row v's unprojected points (z = 0 where unusable; x and y are then meaningless)
// and its normals (x, y, z, curvature; exactly zero where invalid or not wanted), the values
// the NormalMap would hold. The arrays live until the next row.
struct NormalRowView {
  const float* x;
  const float* y;
  const float* z;
  const float* nx;
  const float* ny;
  const float* nz;
  const float* curvature;
};
class NormalRowSink {
 public:
  virtual ~NormalRowSink() = default;
  virtual void Row(int v, const NormalRowView& row) = 0;
};
// Rows v_begin .. v_end - 1 on the calling thread (callers split rows among their threads).
void ComputeNormalRowsCpu(const RawDepth& depth, const shader::NormalsPush& push,
                          const shader::NormalsCellPush& mask, const uint8_t* cells,
                          NormalMethod method, int v_begin, int v_end, NormalRowSink* sink);

// The device buffers of a normal map computed by RecordNormalsVulkan: points and normals
// (vec4 per pixel) and, with_valid, the valid flags (uint8, 4 per word).
struct DeviceNormalMap {
  engine::DeviceBuffer* points = nullptr;
  engine::DeviceBuffer* normals = nullptr;
  engine::DeviceBuffer* valid = nullptr;
};
// Records into `stream` the upload of the raw depth (and mask) and the dispatches that leave
// the normal map in device buffers, for later dispatches of the same stream to read.
DeviceNormalMap RecordNormalsVulkan(engine::VulkanDevice& device, engine::CommandStream& stream,
                                    const RawDepth& depth, const shader::NormalsPush& push,
                                    const shader::NormalsCellPush& mask, const uint8_t* cells,
                                    NormalMethod method, bool with_valid);

}  // namespace internal
}  // namespace vkslam

namespace vkslam::shader {
// The C++ view of the push constants must match the std430 layout the shaders see.
static_assert(sizeof(NormalsPush) == 80 && offsetof(NormalsPush, depth_range) == 32 &&
              offsetof(NormalsPush, size_window) == 48 &&
              offsetof(NormalsPush, depth_format) == 64);
static_assert(sizeof(NormalsCellPush) == 16);
// normals_cross and normals_covariance's push block: NormalsPush, then NormalsCellPush.
struct NormalsPushBlock {
  NormalsPush normals;
  NormalsCellPush mask;
};
static_assert(sizeof(NormalsPushBlock) == 96 && offsetof(NormalsPushBlock, mask) == 80);
static_assert(sizeof(DepthConvertPush) == 32 && offsetof(DepthConvertPush, depth_range) == 8 &&
              offsetof(DepthConvertPush, inv_depth_scale) == 16);
static_assert(sizeof(DownsamplePush) == 32 && offsetof(DownsamplePush, out_size) == 8 &&
              offsetof(DownsamplePush, max_depth_jump_ratio) == 16);
}  // namespace vkslam::shader
