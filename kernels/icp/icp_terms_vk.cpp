// Vulkan path of IcpTerm's reduction: icp_reduce (one NormalSums per block of source points),
// then normal_equations_finish (the blocks in a fixed tree), recorded into the caller's
// stream after its correspondence search.
#include <cstring>

#include "vkslam/kernels/icp/icp_terms_backends.h"
#include "vkslam/kernels/core/normal_equations_internal.h"
#include "vkslam/kernels/search/spatial_grid_backends.h"

namespace vkslam::internal {

void RecordIcpReduceVulkan(engine::CommandStream& stream, IcpTerm::Storage& s,
                           const shader::IcpPush& push, float* sums) {
  using engine::Access;
  engine::VulkanDevice& device = *s.context->vulkan();
  const engine::Workgroup wg{uint32_t(kIcpGroupSize), 1, 1};
  const engine::ComputeKernel& reduce =
      device.Kernel(engine::ShaderId::kIcpReduce, 8, sizeof(shader::IcpPush), wg,
                    {uint32_t(push.mode.x), uint32_t(push.mode.z == 1 ? 1 : 0)});
  const engine::ComputeKernel& finish = device.Kernel(engine::ShaderId::kNormalEquationsFinish, 2,
                                                      sizeof(shader::ReduceCountsPush), wg);
  const int n = push.counts.x;
  const int groups = push.counts.z;
  constexpr size_t kSumsBytes = sizeof(shader::NormalSums);
  engine::DeviceBuffer& partials = device.Workspace("icp.partials", size_t(groups) * kSumsBytes);
  engine::DeviceBuffer& result = device.Workspace("icp.result", kSumsBytes);
  const engine::DeviceBuffer* dummy = s.device_dummy.get();
  const engine::DeviceBuffer* source_normals =
      s.device_source_normals ? s.device_source_normals.get() : dummy;
  const engine::DeviceBuffer* source_cov =
      s.device_source_covariances ? s.device_source_covariances.get() : dummy;
  const engine::DeviceBuffer* target_cov =
      s.device_target_covariances ? s.device_target_covariances.get() : dummy;
  const engine::DeviceBuffer* target_normals = internal::GridTargetNormalsVulkan(*s.target);
  if (target_normals == nullptr) target_normals = dummy;
  stream.Dispatch(reduce,
                  {{s.device_source_points.get(), Access::kRead},
                   {source_normals, Access::kRead},
                   {source_cov, Access::kRead},
                   {&internal::GridTargetPointsVulkan(*s.target), Access::kRead},
                   {target_normals, Access::kRead},
                   {target_cov, Access::kRead},
                   {s.device_pairs.get(), Access::kRead},
                   {&partials, Access::kWrite}},
                  push, uint32_t(groups));
  shader::ReduceCountsPush finish_push{};
  finish_push.counts = shader::ivec4(n, kIcpPointsPerGroup, groups, 0);
  stream.Dispatch(finish, {{&partials, Access::kRead}, {&result, Access::kWrite}}, finish_push,
                  1u);
  stream.Download(result, sums, kSumsBytes);
}

}  // namespace vkslam::internal
