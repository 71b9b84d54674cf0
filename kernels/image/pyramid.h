// Depth-aware 2x2 image pyramid.
//
// Level l+1 pixel (u, v) covers level-l pixels (2u..2u+1, 2v..2v+1) (the last row / column of an
// odd-sized level covers what exists), so level sizes are ceil(w / 2) x ceil(h / 2). Its depth is
// the mean of the valid depths in the block that lie within max_depth_jump_ratio * z_near of the
// nearest valid depth z_near of the block: foreground and background are never averaged across a
// depth edge. 0 where the block has no valid depth. Input level 0 is the depth in metres
// (invalid = 0, NaN or inf; treated alike). Intrinsics per level: PinholeIntrinsics::AtLevel.
//
// Backends agree within kPyramidParityRelative (relative depth) with identical valid masks.
#pragma once

#include <string>
#include <vector>

#include "vkslam/engine/context.h"
#include "vkslam/kernels/core/image.h"

namespace vkslam {

struct PyramidOptions {
  int levels = 3;                     // number of levels including the input, >= 1
  float max_depth_jump_ratio = 0.05f;  // in (0, 1)

  // Empty when every field is in range, else the first broken rule naming the field. That
  // every level holds a pixel depends on the image and is checked by BuildDepthPyramid.
  std::string Validate() const;
};

constexpr double kPyramidParityRelative = 1e-6;

// Returns `levels` images: [0] is a copy of the input with invalid pixels set to 0. On the
// Vulkan backend all levels are computed in one submit. Throws Error (kInvalidArgument) on an
// empty image, a size mismatch, levels < 1, a level that would be empty, or a negative depth.
std::vector<DepthImageF32> BuildDepthPyramid(Context& context, const DepthImageF32& depth_m,
                                             const PyramidOptions& options = {});
// The same into *levels, reusing its images' memory where their sizes already match (per-frame
// use: no image-sized allocation after the first frame).
void BuildDepthPyramid(Context& context, const DepthImageF32& depth_m,
                       const PyramidOptions& options, std::vector<DepthImageF32>* levels);

}  // namespace vkslam
