// Vulkan path of RgbdFrame: the colour and depth images uploaded once, every level computed in
// one submit into buffers the frame owns (they stay on the device for the alignment kernels).
#include <algorithm>

#include "vkslam/engine/vulkan/command_stream.h"
#include "vkslam/kernels/rgbd/rgbd_backends.h"

namespace vkslam::internal {
namespace {

// A level's buffer, kept when it already has the size (RgbdFrame::Reset).
void LevelBuffer(engine::VulkanDevice& device, size_t bytes, const char* what, int level,
                 std::unique_ptr<engine::DeviceBuffer>* buffer) {
  if (*buffer && (*buffer)->bytes() == bytes) return;
  buffer->reset();
  *buffer = std::make_unique<engine::DeviceBuffer>(
      device, bytes, std::string("RGB-D frame ") + what + ", level " + std::to_string(level));
}

}  // namespace

void BuildRgbdFrameVulkan(engine::VulkanDevice& device, const RgbImage& rgb,
                          const DepthImageU16& depth, RgbdFrameStorage* frame) {
  using engine::Access;
  const engine::Workgroup wg = device.ImageWorkgroup();
  const engine::ComputeKernel& luma =
      device.Kernel(engine::ShaderId::kRgbdLuma, 2, sizeof(shader::ImageSizePush), wg);
  const engine::ComputeKernel& to_metres =
      device.Kernel(engine::ShaderId::kDepthToMetres, 2, sizeof(shader::DepthConvertPush), wg);
  const engine::ComputeKernel& bilateral =
      device.Kernel(engine::ShaderId::kRgbdBilateral, 2, sizeof(shader::BilateralPush), wg);
  const engine::ComputeKernel& depth_down =
      device.Kernel(engine::ShaderId::kDepthDownsample, 2, sizeof(shader::DownsamplePush), wg);
  const engine::ComputeKernel& intensity_down =
      device.Kernel(engine::ShaderId::kRgbdIntensityDownsample, 2, sizeof(shader::ImageSizePush), wg);
  const engine::ComputeKernel& gradient =
      device.Kernel(engine::ShaderId::kRgbdGradient, 2, sizeof(shader::ImageSizePush), wg);
  const engine::ComputeKernel& normals =
      device.Kernel(engine::ShaderId::kNormalsCross, 4, sizeof(shader::NormalsPushBlock), wg);

  const int levels = int(frame->widths.size());
  frame->levels.resize(size_t(levels));
  for (int l = 0; l < levels; ++l) {
    RgbdLevelDevice& level = frame->levels[l];
    const size_t n = frame->pixels(l);
    LevelBuffer(device, n * 4, "depth", l, &level.depth);
    LevelBuffer(device, n * 4, "intensity", l, &level.intensity);
    LevelBuffer(device, n * 8, "gradient", l, &level.gradient);
    LevelBuffer(device, n * 16, "points", l, &level.points);
    LevelBuffer(device, n * 16, "normals", l, &level.normals);
  }
  const size_t n0 = frame->pixels(0);
  // Upload buffers hold whole words: 3 bytes per pixel of colour, 2 of depth.
  engine::DeviceBuffer& rgb_words = device.Workspace("rgbd.rgb", (3 * n0 + 3) / 4 * 4);
  engine::DeviceBuffer& raw_depth = device.Workspace("rgbd.raw_depth", (2 * n0 + 3) / 4 * 4);
  engine::DeviceBuffer& unfiltered = device.Workspace("rgbd.unfiltered_depth", n0 * 4);
  engine::DeviceBuffer& no_mask = device.Workspace("rgbd.no_cell_mask", 16);
  const bool filter = frame->options.bilateral.enabled;
  const int w0 = frame->widths[0], h0 = frame->heights[0];
  auto groups = [&](int w, int h) {
    return std::make_pair(engine::GroupsFor(uint32_t(w), wg.x), engine::GroupsFor(uint32_t(h), wg.y));
  };

  engine::CommandStream stream(device);
  stream.Upload(rgb_words, rgb.data.data(), 3 * n0);
  stream.Upload(raw_depth, depth.data.data(), 2 * n0);
  RgbdLevelDevice& top = frame->levels[0];
  auto [gx0, gy0] = groups(w0, h0);
  shader::ImageSizePush size0{};
  size0.size = shader::ivec4(w0, h0, w0, h0);
  stream.Dispatch(luma, {{&rgb_words, Access::kRead}, {top.intensity.get(), Access::kWrite}},
                  size0, gx0, gy0);
  shader::DepthConvertPush convert{};
  convert.size = shader::ivec2(w0, h0);
  convert.depth_range = shader::vec2(frame->options.min_depth_m, frame->options.max_depth_m);
  convert.inv_depth_scale = 1.0f / frame->options.depth_scale;
  convert.input_is_float = 0;
  engine::DeviceBuffer* metres = filter ? &unfiltered : top.depth.get();
  stream.Dispatch(to_metres, {{&raw_depth, Access::kRead}, {metres, Access::kWrite}}, convert,
                  gx0, gy0);
  if (filter) {
    stream.Dispatch(bilateral, {{&unfiltered, Access::kRead}, {top.depth.get(), Access::kWrite}},
                    FrameBilateralPush(*frame), gx0, gy0);
  }
  for (int l = 0; l < levels; ++l) {
    RgbdLevelDevice& level = frame->levels[l];
    const int w = frame->widths[l], h = frame->heights[l];
    auto [gx, gy] = groups(w, h);
    if (l > 0) {
      RgbdLevelDevice& fine = frame->levels[l - 1];
      const int fw = frame->widths[l - 1], fh = frame->heights[l - 1];
      shader::ImageSizePush sizes{};
      sizes.size = shader::ivec4(fw, fh, w, h);
      stream.Dispatch(intensity_down,
                      {{fine.intensity.get(), Access::kRead}, {level.intensity.get(), Access::kWrite}},
                      sizes, gx, gy);
      shader::DownsamplePush down{};
      down.in_size = shader::ivec2(fw, fh);
      down.out_size = shader::ivec2(w, h);
      down.max_depth_jump_ratio = frame->options.max_depth_jump_ratio;
      stream.Dispatch(depth_down,
                      {{fine.depth.get(), Access::kRead}, {level.depth.get(), Access::kWrite}},
                      down, gx, gy);
    }
    shader::ImageSizePush size{};
    size.size = shader::ivec4(w, h, w, h);
    stream.Dispatch(gradient,
                    {{level.intensity.get(), Access::kRead}, {level.gradient.get(), Access::kWrite}},
                    size, gx, gy);
    shader::NormalsPushBlock block{};
    block.normals = FrameNormalsPush(*frame, l);
    stream.Dispatch(normals,
                    {{level.depth.get(), Access::kRead},
                     {level.points.get(), Access::kWrite},
                     {level.normals.get(), Access::kWrite},
                     {&no_mask, Access::kRead}},
                    block, gx, gy);
  }
  stream.Submit();
}

}  // namespace vkslam::internal
