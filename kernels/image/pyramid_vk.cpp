// Vulkan path of BuildDepthPyramid: one upload, level 0 sanitized by depth_to_metres, each
// further level by depth_downsample, all in one submit; every level read back.
#include "vkslam/engine/vulkan/command_stream.h"
#include "vkslam/kernels/image/normals_backends.h"
#include "vkslam/kernels/image/pyramid_backends.h"

namespace vkslam {
namespace internal {

void BuildDepthPyramidVulkan(engine::VulkanDevice& device, const DepthImageF32& depth_m,
                             const PyramidOptions& options, std::vector<DepthImageF32>* levels) {
  using engine::Access;
  const engine::Workgroup wg = device.ImageWorkgroup();
  const engine::ComputeKernel& to_metres =
      device.Kernel(engine::ShaderId::kDepthToMetres, 2, sizeof(shader::DepthConvertPush), wg);
  const engine::ComputeKernel& downsample =
      device.Kernel(engine::ShaderId::kDepthDownsample, 2, sizeof(shader::DownsamplePush), wg);

  levels->clear();
  levels->emplace_back(depth_m.width, depth_m.height);
  for (int l = 1; l < options.levels; ++l) {
    const DepthImageF32& fine = levels->back();
    levels->emplace_back(CoarserSize(fine.width), CoarserSize(fine.height));
  }
  const size_t in_bytes = depth_m.data.size() * sizeof(float);
  engine::DeviceBuffer& raw = device.Workspace("pyramid.raw", in_bytes);
  std::vector<engine::DeviceBuffer*> buffers;
  for (int l = 0; l < options.levels; ++l) {
    buffers.push_back(&device.Workspace("pyramid.level" + std::to_string(l),
                                        (*levels)[l].data.size() * sizeof(float)));
  }

  engine::CommandStream stream(device);
  stream.Upload(raw, depth_m.data.data(), in_bytes);
  shader::DepthConvertPush convert{};
  convert.size = shader::ivec2(depth_m.width, depth_m.height);
  convert.depth_range = shader::vec2(0.0f, 3.0e38f);
  convert.inv_depth_scale = 1.0f;
  convert.input_is_float = 1;
  stream.Dispatch(to_metres, {{&raw, Access::kRead}, {buffers[0], Access::kWrite}}, convert,
                  engine::GroupsFor(depth_m.width, wg.x), engine::GroupsFor(depth_m.height, wg.y));
  for (int l = 1; l < options.levels; ++l) {
    const DepthImageF32& fine = (*levels)[l - 1];
    const DepthImageF32& coarse = (*levels)[l];
    shader::DownsamplePush push{};
    push.in_size = shader::ivec2(fine.width, fine.height);
    push.out_size = shader::ivec2(coarse.width, coarse.height);
    push.max_depth_jump_ratio = options.max_depth_jump_ratio;
    stream.Dispatch(downsample, {{buffers[l - 1], Access::kRead}, {buffers[l], Access::kWrite}},
                    push, engine::GroupsFor(coarse.width, wg.x),
                    engine::GroupsFor(coarse.height, wg.y));
  }
  for (int l = 0; l < options.levels; ++l) {
    stream.Download(*buffers[l], (*levels)[l].data.data(), (*levels)[l].data.size() * sizeof(float));
  }
  stream.Submit();
}

}  // namespace internal
}  // namespace vkslam
