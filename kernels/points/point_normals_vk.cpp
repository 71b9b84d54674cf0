// Vulkan path of EstimatePointNormals / EstimateGicpCovariances: upload points (as vec4) and the
// neighbour lists, one dispatch of point_normals.comp, download what was asked: one submit.
#include <vector>

#include "vkslam/engine/vulkan/command_stream.h"
#include "vkslam/kernels/points/point_kernels_backends.h"

namespace vkslam {
namespace internal {
void RecordPointNormalsVulkan(engine::VulkanDevice& device, engine::CommandStream& stream,
                              const engine::DeviceBuffer& points,
                              const engine::DeviceBuffer& neighbours,
                              const shader::PointNormalsPush& push,
                              const engine::DeviceBuffer* normals,
                              const engine::DeviceBuffer* covariances) {
  using engine::Access;
  const engine::Workgroup wg = LinearWorkgroup(device);
  const engine::ComputeKernel& kernel =
      device.Kernel(engine::ShaderId::kPointNormals, 4, sizeof(shader::PointNormalsPush), wg);
  // Every binding needs a buffer; an output not asked for gets a small stand-in the shader
  // never writes (its output bit is clear).
  const bool want_normals = (push.size.w & VKSLAM_POINT_NORMALS_WRITE_NORMALS) != 0;
  const bool want_covariances = (push.size.w & VKSLAM_POINT_NORMALS_WRITE_COVARIANCES) != 0;
  const engine::DeviceBuffer* normals_binding = want_normals ? normals : nullptr;
  const engine::DeviceBuffer* covariances_binding = want_covariances ? covariances : nullptr;
  if (normals_binding == nullptr) {
    normals_binding = &device.Workspace("point_normals.unused_normals", 32);
  }
  if (covariances_binding == nullptr) {
    covariances_binding = &device.Workspace("point_normals.unused_covariances", 32);
  }
  const FoldedGroups groups = FoldedGroupsFor(size_t(push.size.x), wg.x);
  stream.Dispatch(kernel,
                  {{&points, Access::kRead},
                   {&neighbours, Access::kRead},
                   {normals_binding, Access::kWrite},
                   {covariances_binding, Access::kWrite}},
                  push, groups.x, groups.y);
}

void PointNormalsVulkan(engine::VulkanDevice& device, const Eigen::Vector3f* points,
                        const int32_t* neighbours, const shader::PointNormalsPush& push,
                        Eigen::Vector4f* normals, Eigen::Vector4f* covariances) {
  static_assert(sizeof(Eigen::Vector4f) == 16, "vec4 elements must be 4 packed floats");
  const size_t n = size_t(push.size.x);
  const size_t k = size_t(push.size.y);
  std::vector<Eigen::Vector4f> points4(n);
  for (size_t i = 0; i < n; ++i) points4[i] << points[i], 0.0f;
  engine::DeviceBuffer& points_buffer = device.Workspace("point_normals.points", n * 16);
  engine::DeviceBuffer& lists_buffer =
      device.Workspace("point_normals.neighbours", n * k * sizeof(int32_t));
  const bool want_normals =
      normals != nullptr && (push.size.w & VKSLAM_POINT_NORMALS_WRITE_NORMALS);
  const bool want_covariances =
      covariances != nullptr && (push.size.w & VKSLAM_POINT_NORMALS_WRITE_COVARIANCES);
  shader::PointNormalsPush p = push;
  p.size.w = (want_normals ? VKSLAM_POINT_NORMALS_WRITE_NORMALS : 0) |
             (want_covariances ? VKSLAM_POINT_NORMALS_WRITE_COVARIANCES : 0);
  engine::DeviceBuffer* normals_buffer =
      want_normals ? &device.Workspace("point_normals.normals", n * 16) : nullptr;
  engine::DeviceBuffer* covariances_buffer =
      want_covariances ? &device.Workspace("point_normals.covariances", n * 32) : nullptr;
  engine::CommandStream stream(device);
  stream.Upload(points_buffer, points4.data(), n * 16);
  stream.Upload(lists_buffer, neighbours, n * k * sizeof(int32_t));
  RecordPointNormalsVulkan(device, stream, points_buffer, lists_buffer, p, normals_buffer,
                           covariances_buffer);
  if (want_normals) stream.Download(*normals_buffer, normals, n * 16);
  if (want_covariances) stream.Download(*covariances_buffer, covariances, n * 32);
  stream.Submit();
}

}  // namespace internal
}  // namespace vkslam
