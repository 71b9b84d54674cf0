// Keyframe images kept for loop verification, at half resolution: a quarter of the memory
// (0.38 MB per VGA keyframe instead of 1.5 MB), and verification that aligns at 320 x 240 is
// about four times cheaper per iteration than at full size while still resolving millimetres.
#pragma once

#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/core/image.h"

namespace vkslam {

struct KeyframeImages {
  RgbImage rgb;
  DepthImageU16 depth;
  PinholeIntrinsics intrinsics;
};

// Each output pixel from a 2x2 block (odd last rows and columns dropped): colour the mean of
// the four; depth the mean of the valid depths within max_depth_jump_ratio of the block's
// nearest valid depth (so a block across an object border keeps the near surface instead of
// inventing a depth between the two), 0 when none is valid. Intrinsics as
// PinholeIntrinsics::AtLevel(1). Error (kInvalidArgument) for images of different sizes or
// smaller than 2 x 2.
KeyframeImages HalfResolution(const RgbImage& rgb, const DepthImageU16& depth,
                              const PinholeIntrinsics& intrinsics, float max_depth_jump_ratio);

}  // namespace vkslam
