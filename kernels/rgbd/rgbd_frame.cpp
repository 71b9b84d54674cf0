// Validates RgbdFrame's inputs once, builds it on the chosen backend, reads levels back.
#include <cmath>
#include <cstring>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/engine/vulkan/command_stream.h"
#include "vkslam/kernels/image/pyramid_backends.h"
#include "vkslam/kernels/rgbd/rgbd_backends.h"

namespace vkslam {
namespace {

std::string SizeText(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

template <typename T>
void CheckImage(const Image<T>& image, const char* what) {
  if (image.width <= 0 || image.height <= 0) {
    ThrowInvalidArgument(std::string("RgbdFrame: ") + what + " is empty (" +
            SizeText(image.width, image.height) + ")");
  }
  if (image.data.size() != size_t(image.width) * size_t(image.height)) {
    ThrowInvalidArgument(std::string("RgbdFrame: ") + what + " has " + std::to_string(image.data.size()) +
            " pixels but width x height = " + SizeText(image.width, image.height));
  }
}

constexpr int kSmallestLevelSide = 8;

}  // namespace

std::string BilateralOptions::Validate() const {
  if (!enabled) return {};
  return FieldCheck("BilateralOptions")
      .InRange("radius", radius, 1, 7)
      .Positive("sigma_space_px", sigma_space_px)
      .Positive("sigma_depth_m", sigma_depth_m)
      .problem();
}

std::string RgbdFrameOptions::Validate() const {
  return FieldCheck("RgbdFrameOptions")
      .InRange("levels", levels, 1, 12)
      .Positive("depth_scale", depth_scale)
      .Rule(min_depth_m >= 0.f, "min_depth_m", min_depth_m, "must be >= 0")
      .Above("max_depth_m", max_depth_m, "min_depth_m", min_depth_m)
      .Rule(max_depth_jump_ratio > 0.f && max_depth_jump_ratio < 1.f, "max_depth_jump_ratio",
            max_depth_jump_ratio, "must be in (0, 1)")
      .Nested("bilateral", bilateral.Validate())
      .problem();
}

namespace internal {

shader::NormalsPush FrameNormalsPush(const RgbdFrameStorage& frame, int level) {
  NormalOptions o;
  o.method = NormalMethod::kCrossProduct;
  o.max_depth_jump_ratio = frame.options.max_depth_jump_ratio;
  // Level depths are already sanitized to the frame's range: 0 = invalid.
  o.min_depth_m = 0.0f;
  o.max_depth_m = 3.0e38f;
  const internal::RawDepth raw{nullptr, true, frame.widths[level], frame.heights[level]};
  return internal::PrepareNormals(raw, frame.intrinsics.AtLevel(level), o, nullptr).push;
}

shader::BilateralPush FrameBilateralPush(const RgbdFrameStorage& frame) {
  const BilateralOptions& b = frame.options.bilateral;
  shader::BilateralPush p{};
  p.size_radius = shader::ivec4(frame.widths[0], frame.heights[0], b.radius, 0);
  p.weights = shader::vec4(1.0f / (2.0f * b.sigma_space_px * b.sigma_space_px),
                           1.0f / (2.0f * b.sigma_depth_m * b.sigma_depth_m),
                           3.0f * b.sigma_depth_m, 0.0f);
  return p;
}

}  // namespace internal

RgbdFrame::RgbdFrame(Context& context, const RgbImage& rgb, const DepthImageU16& depth,
                     const PinholeIntrinsics& intrinsics, const RgbdFrameOptions& options)
    : storage_(std::make_unique<internal::RgbdFrameStorage>()) {
  Reset(context, rgb, depth, intrinsics, options);
}

void RgbdFrame::Reset(Context& context, const RgbImage& rgb, const DepthImageU16& depth,
                      const PinholeIntrinsics& intrinsics, const RgbdFrameOptions& options) {
  CheckImage(rgb, "colour image");
  CheckImage(depth, "depth image");
  if (rgb.width != depth.width || rgb.height != depth.height) {
    ThrowInvalidArgument("RgbdFrame: colour image " + SizeText(rgb.width, rgb.height) + " and depth image " +
            SizeText(depth.width, depth.height) + " differ in size");
  }
  intrinsics.Validate();
  ThrowIfInvalid(options.Validate());
  internal::RgbdFrameStorage& s = *storage_;
  if (s.backend != context.backend() ||
      (context.backend() == Backend::kVulkan && s.device != context.vulkan())) {
    s = internal::RgbdFrameStorage();  // another device: nothing to reuse
  }
  s.options = options;
  s.intrinsics = intrinsics;
  s.widths.clear();
  s.heights.clear();
  int w = depth.width, h = depth.height;
  for (int l = 0; l < options.levels; ++l) {
    if (w < kSmallestLevelSide || h < kSmallestLevelSide) {
      ThrowInvalidArgument("RgbdFrame: " + std::to_string(options.levels) + " levels from " +
              SizeText(depth.width, depth.height) + ": level " + std::to_string(l) + " would be " +
              SizeText(w, h) + ", below " + SizeText(kSmallestLevelSide, kSmallestLevelSide));
    }
    s.widths.push_back(w);
    s.heights.push_back(h);
    w = internal::CoarserSize(w);
    h = internal::CoarserSize(h);
  }
  s.backend = context.backend();
  if (s.backend == Backend::kVulkan) {
    s.device = context.vulkan();
    internal::BuildRgbdFrameVulkan(*s.device, rgb, depth, &s);
  } else {
    internal::BuildRgbdFrameCpu(rgb, depth, context.cpu_threads(), &s);
  }
}

RgbdFrame::~RgbdFrame() = default;
RgbdFrame::RgbdFrame(RgbdFrame&&) noexcept = default;
RgbdFrame& RgbdFrame::operator=(RgbdFrame&&) noexcept = default;

int RgbdFrame::levels() const { return int(storage_->widths.size()); }
const RgbdFrameOptions& RgbdFrame::options() const { return storage_->options; }
Backend RgbdFrame::backend() const { return storage_->backend; }

namespace {
void CheckLevel(const internal::RgbdFrameStorage& s, int level) {
  if (level < 0 || level >= int(s.widths.size())) {
    ThrowInvalidArgument("RgbdFrame: level " + std::to_string(level) + " is not in [0, " +
            std::to_string(s.widths.size()) + ")");
  }
}

// Copies `bytes` of a level buffer (Vulkan) or host array into dst.
void ReadBack(const internal::RgbdFrameStorage& s, const engine::DeviceBuffer& buffer, void* dst,
              size_t bytes) {
  engine::CommandStream stream(*s.device);
  stream.Download(buffer, dst, bytes);
  stream.Submit();
}
}  // namespace

int RgbdFrame::width(int level) const {
  CheckLevel(*storage_, level);
  return storage_->widths[level];
}
int RgbdFrame::height(int level) const {
  CheckLevel(*storage_, level);
  return storage_->heights[level];
}
PinholeIntrinsics RgbdFrame::intrinsics(int level) const {
  CheckLevel(*storage_, level);
  return storage_->intrinsics.AtLevel(level);
}

namespace {
// Level `level` of one per-pixel array: read back from `device_buffer` (Vulkan) or copied
// from `host` (CPU).
template <typename T>
Image<T> LevelImage(const internal::RgbdFrameStorage& s, int level,
                    std::unique_ptr<engine::DeviceBuffer> internal::RgbdLevelDevice::*device_buffer,
                    const std::vector<T>& (*host)(const internal::RgbdLevelHost&)) {
  Image<T> out;
  out.width = s.widths[level];
  out.height = s.heights[level];
  if (s.backend == Backend::kVulkan) {
    out.data.resize(s.pixels(level));
    ReadBack(s, *(s.levels[level].*device_buffer), out.data.data(), out.size() * sizeof(T));
  } else {
    out.data = host(s.host[level]);
  }
  return out;
}
}  // namespace

DepthImageF32 RgbdFrame::Depth(int level) const {
  CheckLevel(*storage_, level);
  return LevelImage<float>(*storage_, level, &internal::RgbdLevelDevice::depth,
                           [](const internal::RgbdLevelHost& h) -> const std::vector<float>& { return h.depth; });
}

Image<float> RgbdFrame::Intensity(int level) const {
  CheckLevel(*storage_, level);
  return LevelImage<float>(*storage_, level, &internal::RgbdLevelDevice::intensity,
                           [](const internal::RgbdLevelHost& h) -> const std::vector<float>& { return h.intensity; });
}

Image<Eigen::Vector2f> RgbdFrame::Gradient(int level) const {
  CheckLevel(*storage_, level);
  return LevelImage<Eigen::Vector2f>(
      *storage_, level, &internal::RgbdLevelDevice::gradient,
      [](const internal::RgbdLevelHost& h) -> const std::vector<Eigen::Vector2f>& { return h.gradient; });
}

Vec4Image RgbdFrame::Points(int level) const {
  CheckLevel(*storage_, level);
  return LevelImage<Eigen::Vector4f>(
      *storage_, level, &internal::RgbdLevelDevice::points,
      [](const internal::RgbdLevelHost& h) -> const std::vector<Eigen::Vector4f>& { return h.normals.points; });
}

Vec4Image RgbdFrame::Normals(int level) const {
  CheckLevel(*storage_, level);
  return LevelImage<Eigen::Vector4f>(
      *storage_, level, &internal::RgbdLevelDevice::normals,
      [](const internal::RgbdLevelHost& h) -> const std::vector<Eigen::Vector4f>& { return h.normals.normals; });
}

}  // namespace vkslam
