// Vulkan path of ComputeNormals: upload the raw depth once, estimate normals in one dispatch
// (which converts the raw words itself), read back points and normals: one submit.
#include <algorithm>
#include <cstring>

#include "vkslam/engine/vulkan/command_stream.h"
#include "vkslam/kernels/core/dispatch_internal.h"
#include "vkslam/kernels/image/normals_backends.h"

namespace vkslam {
namespace internal {
namespace {

// Covariance workgroup and pixels per invocation. On CPU devices (lavapipe) every shared or
// storage access is a per-lane scalar loop, so each invocation computes a column of 8 pixels
// and reads each depth of its windows once (8x2 groups: an 8x16-pixel block per group,
// measured best among 8x1..16x4 with 2..16 rows). Elsewhere one pixel per invocation.
struct CovarianceShape {
  engine::Workgroup workgroup;
  uint32_t rows = 1;
};

CovarianceShape CovarianceShapeFor(const engine::VulkanDevice& device) {
  if (device.info().type == "cpu") return {{8, 2, 1}, 8};
  return {device.ImageWorkgroup(), 1};
}

// Copies the mapped results into *out and derives the valid mask from the copied normals while
// they are in cache: one pass over each buffer (a VGA map is 10 MB). One thread on purpose: an
// OpenMP region here made lavapipe's next dispatch wait for spinning workers on a 2-core host
// (measured: wall - device 6-8 ms with 2 threads vs 0.8-1.0 ms with one).
void CopyResults(const float* points, const float* normals, size_t n, NormalMap* out) {
  constexpr size_t kBlock = 4096;  // pixels per step (64 KiB per buffer)
  float* dst_points = out->points.data()->data();
  float* dst_normals = out->normals.data()->data();
  uint8_t* valid = out->valid.data();
  for (size_t begin = 0; begin < n; begin += kBlock) {
    const size_t end = std::min(n, begin + kBlock);
    std::memcpy(dst_points + 4 * begin, points + 4 * begin, (end - begin) * 16);
    std::memcpy(dst_normals + 4 * begin, normals + 4 * begin, (end - begin) * 16);
    for (size_t i = begin; i < end; ++i) {
      const float* normal = dst_normals + 4 * i;
      valid[i] = (normal[0] != 0.0f) | (normal[1] != 0.0f) | (normal[2] != 0.0f);
    }
  }
}

}  // namespace

DeviceNormalMap RecordNormalsVulkan(engine::VulkanDevice& device, engine::CommandStream& stream,
                                    const RawDepth& depth, const shader::NormalsPush& push,
                                    const shader::NormalsCellPush& mask, const uint8_t* cells,
                                    NormalMethod method, bool with_valid) {
  using engine::Access;
  const size_t n = size_t(depth.width) * size_t(depth.height);
  const size_t raw_bytes = n * (depth.is_float ? sizeof(float) : sizeof(uint16_t));
  engine::DeviceBuffer& raw = device.Workspace("normals.raw_depth", raw_bytes);
  DeviceNormalMap out;
  out.points = &device.Workspace("normals.points", n * 16);
  out.normals = &device.Workspace("normals.normals", n * 16);
  // Binding 3 always needs a buffer; without a mask a word of zeros stands in.
  const size_t cell_bytes =
      mask.cells.x != 0 ? size_t(mask.cells.z) * size_t(mask.cells.w) : size_t(0);
  engine::DeviceBuffer& cell_mask =
      device.Workspace("normals.cell_mask", std::max<size_t>(16, (cell_bytes + 3) / 4 * 4));
  const bool cross = method == NormalMethod::kCrossProduct;
  const CovarianceShape shape =
      cross ? CovarianceShape{device.ImageWorkgroup(), 1} : CovarianceShapeFor(device);
  const engine::Workgroup wg = shape.workgroup;
  const engine::ComputeKernel& estimate =
      cross
          ? device.Kernel(engine::ShaderId::kNormalsCross, 4, sizeof(shader::NormalsPushBlock), wg)
          : device.Kernel(engine::ShaderId::kNormalsCovariance, 4, sizeof(shader::NormalsPushBlock),
                          wg, {uint32_t(push.size_window.z), shape.rows});
  const uint32_t gx = engine::GroupsFor(depth.width, wg.x);
  const uint32_t gy = engine::GroupsFor(depth.height, wg.y * shape.rows);
  stream.Upload(raw, depth.data, raw_bytes);
  if (cell_bytes > 0) stream.Upload(cell_mask, cells, cell_bytes);
  const shader::NormalsPushBlock block{push, mask};
  stream.Dispatch(estimate,
                  {{&raw, Access::kRead},
                   {out.points, Access::kWrite},
                   {out.normals, Access::kWrite},
                   {&cell_mask, Access::kRead}},
                  block, gx, gy);
  if (with_valid) {
    const engine::Workgroup image = device.ImageWorkgroup();
    const engine::Workgroup linear{image.x * image.y, 1, 1};
    const engine::ComputeKernel& flags =
        device.Kernel(engine::ShaderId::kNormalsValid, 2, 16, linear);
    out.valid = &device.Workspace("normals.valid", std::max<size_t>(16, (n + 3) / 4 * 4));
    const size_t words = (n + 3) / 4;
    const FoldedGroups g = FoldedGroupsFor(words, linear.x);
    const shader::ivec4 size(int(n), 0, 0, 0);
    stream.Dispatch(flags, {{out.normals, Access::kRead}, {out.valid, Access::kWrite}}, size, g.x,
                    g.y);
  }
  return out;
}

void ComputeNormalsVulkan(engine::VulkanDevice& device, const RawDepth& depth,
                          const shader::NormalsPush& push, const shader::NormalsCellPush& mask,
                          const uint8_t* cells, NormalMethod method, NormalMap* out) {
  static_assert(sizeof(Eigen::Vector4f) == 16, "NormalMap elements must be 4 packed floats");
  const size_t n = size_t(depth.width) * size_t(depth.height);
  engine::CommandStream stream(device);
  const DeviceNormalMap map =
      RecordNormalsVulkan(device, stream, depth, push, mask, cells, method, false);
  // Both consumers run in order inside Submit(): the first only keeps its pointer.
  const void* points_host = nullptr;
  stream.Download(*map.points, n * 16, [&points_host](const void* data) { points_host = data; });
  stream.Download(*map.normals, n * 16, [&points_host, n, out](const void* data) {
    CopyResults(static_cast<const float*>(points_host), static_cast<const float*>(data), n, out);
  });
  stream.Submit();
}

}  // namespace internal
}  // namespace vkslam
