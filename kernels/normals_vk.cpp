// Vulkan path of ComputeNormals: upload the raw depth once, estimate normals in one dispatch
// (which converts the raw words itself), read back points and normals: one submit.
#include <cstring>

#include "vkslam/engine/command_stream.h"
#include "vkslam/kernels/normals_backends.h"

namespace vkslam {

void ComputeNormalsVulkan(engine::VulkanDevice& device, const RawDepth& depth,
                          const shader::NormalsPush& push, NormalMethod method, NormalMap* out) {
  using engine::Access;
  const size_t n = size_t(depth.width) * size_t(depth.height);
  const size_t raw_bytes = n * (depth.is_float ? sizeof(float) : sizeof(uint16_t));
  engine::DeviceBuffer& raw = device.Workspace("normals.raw_depth", raw_bytes);
  engine::DeviceBuffer& points = device.Workspace("normals.points", n * 16);
  engine::DeviceBuffer& normals = device.Workspace("normals.normals", n * 16);
  const engine::Workgroup wg = device.ImageWorkgroup();
  const bool cross = method == NormalMethod::kCrossProduct;
  const engine::ComputeKernel& estimate =
      cross ? device.Kernel("normals_cross", 3, sizeof(shader::NormalsPush), wg)
            : device.Kernel("normals_covariance", 3, sizeof(shader::NormalsPush), wg,
                            {uint32_t(push.size_window.z)});
  const uint32_t gx = engine::GroupsFor(depth.width, wg.x);
  const uint32_t gy = engine::GroupsFor(depth.height, wg.y);

  engine::CommandStream stream(device);
  stream.Upload(raw, depth.data, raw_bytes);
  stream.Dispatch(estimate,
                  {{&raw, Access::kRead}, {&points, Access::kWrite}, {&normals, Access::kWrite}},
                  push, gx, gy);
  stream.Download(points, out->points.data(), n * 16);
  stream.Download(normals, n * 16, [out, n](const void* data) {
    const float* src = static_cast<const float*>(data);
    std::memcpy(out->normals.data(), src, n * 16);
    uint8_t* valid = out->valid.data();
    for (size_t i = 0; i < n; ++i) {
      valid[i] = (src[4 * i] != 0.0f) | (src[4 * i + 1] != 0.0f) | (src[4 * i + 2] != 0.0f);
    }
  });
  stream.Submit();
}

}  // namespace vkslam
