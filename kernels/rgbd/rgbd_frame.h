// A device-resident RGB-D frame: what dense alignment reads, computed once per frame.
//
// From an 8-bit RGB image and a registered uint16 depth image (same size) RgbdFrame builds, per
// pyramid level l = 0 .. levels - 1 (level 0 = full resolution; sizes ceil(w / 2^l) as in
// kernels/image/pyramid.h; intrinsics PinholeIntrinsics::AtLevel(l)):
//   depth      metres; 0 where the sensor gave nothing or the depth lies outside
//              [min_depth_m, max_depth_m]. Level 0 optionally bilateral-filtered; coarser levels
//              by the depth-aware 2x2 reduction of kernels/image/pyramid.h (no averaging across
//              depth edges).
//   intensity  BT.601 luma (0.299 R + 0.587 G + 0.114 B) / 255 in [0, 1]; coarser levels are
//              2x2 block means.
//   gradient   (dI/du, dI/dv) per pixel of that level: central differences, one-sided at the
//              image border (intensity units per pixel).
//   points     (x, y, z, 1) camera-frame point of each valid depth, (0, 0, 0, 0) elsewhere.
//   normals    cross-product normals of that level's depth (kernels/image/normals.h, kCrossProduct,
//              same depth-jump test), (n, curvature), oriented toward the camera; 0 where
//              invalid.
// On the Vulkan backend the two images are uploaded once and everything above is computed in
// one submit and stays in device buffers for the alignment kernels; nothing is read back
// unless a getter below is called. On the CPU backend the same data lives in host memory.
//
// Bilateral filter (optional, off by default): for a valid centre z_c, the mean of the valid
// depths z_n in a (2 radius + 1)^2 window with |z_n - z_c| <= 3 sigma_depth, weighted by
// exp(-d^2 / (2 sigma_space^2) - (z_n - z_c)^2 / (2 sigma_depth^2)) (d = pixel distance).
//
// Parity: the backends run the same per-pixel math (shaders/common/rgbd.glsl); depths agree
// within kFrameParityRelative (relative), intensities and gradients within kFrameParityAbs,
// points and normals as kernels/image/normals.h states.
//
// Errors (vkslam::Error, kInvalidArgument): empty images, data size != width * height, colour
// and depth sizes that differ, bad intrinsics, levels < 1 or a coarsest level below 8x8 pixels,
// depth_scale <= 0, not 0 <= min_depth_m < max_depth_m, bilateral parameters out of range.
// A frame whose depth has no valid pixel is accepted (alignment then reports no inliers).
// Images larger than the device's storage-buffer range are refused with kUnsupported.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

#include "vkslam/engine/context.h"
#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/core/image.h"

namespace vkslam {

struct BilateralOptions {
  bool enabled = false;
  int radius = 2;               // window radius in pixels, [1, 7]
  float sigma_space_px = 2.0f;  // > 0
  float sigma_depth_m = 0.02f;  // > 0

  // Empty when every field is in range (or the filter is disabled), else the first broken
  // rule naming the field.
  std::string Validate() const;
};

struct RgbdFrameOptions {
  int levels = 4;               // pyramid levels including full resolution, >= 1
  float depth_scale = 5000.0f;  // sensor units per metre (TUM / Kinect: 5000)
  float min_depth_m = 0.0f;     // depths outside [min, max] are treated as invalid
  float max_depth_m = 8.0f;
  float max_depth_jump_ratio = 0.05f;  // pyramid and normals: |z_n - z_c| <= ratio z_c, (0, 1)
  BilateralOptions bilateral;

  // Empty when every field is in range, else the first broken rule naming the field. That
  // every level is at least 8x8 pixels depends on the images and is checked by RgbdFrame.
  std::string Validate() const;
};

constexpr double kFrameParityRelative = 1e-5;
constexpr double kFrameParityAbs = 1e-5;

namespace internal {
struct RgbdFrameStorage;  // kernels/rgbd/rgbd_backends.h
}

class RgbdFrame {
 public:
  // Builds the frame on `context`'s backend. The context must outlive the frame.
  RgbdFrame(Context& context, const RgbImage& rgb, const DepthImageU16& depth,
            const PinholeIntrinsics& intrinsics, const RgbdFrameOptions& options = {});
  // Rebuilds the frame from new images, reusing its memory (host arrays or device buffers)
  // where the sizes match: per-frame use without allocating. Same rules as the constructor; on
  // error the frame's contents are unspecified.
  void Reset(Context& context, const RgbImage& rgb, const DepthImageU16& depth,
             const PinholeIntrinsics& intrinsics, const RgbdFrameOptions& options = {});
  ~RgbdFrame();
  RgbdFrame(RgbdFrame&&) noexcept;
  RgbdFrame& operator=(RgbdFrame&&) noexcept;
  RgbdFrame(const RgbdFrame&) = delete;
  RgbdFrame& operator=(const RgbdFrame&) = delete;

  int levels() const;
  int width(int level) const;
  int height(int level) const;
  PinholeIntrinsics intrinsics(int level) const;
  const RgbdFrameOptions& options() const;
  Backend backend() const;

  // Host copies of one level (read back from the device on the Vulkan backend; for tests,
  // tools and pictures, not for per-frame use). Throw kInvalidArgument for a bad level.
  DepthImageF32 Depth(int level) const;
  Image<float> Intensity(int level) const;
  Image<Eigen::Vector2f> Gradient(int level) const;
  Vec4Image Points(int level) const;
  Vec4Image Normals(int level) const;

  // Internal: the per-level storage the alignment kernels bind.
  const internal::RgbdFrameStorage& storage() const { return *storage_; }

 private:
  std::unique_ptr<internal::RgbdFrameStorage> storage_;
};

}  // namespace vkslam
