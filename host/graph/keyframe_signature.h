// A keyframe's appearance in a few hundred numbers, for loop-candidate ranking.
//
// The colour image's intensity and the depth (metres) are averaged over a grid of 32 x 24
// cells (a thumbnail that ignores the small shifts, blur and noise between two views of one
// place), and each of the two thumbnails is made zero-mean and unit-norm over its cells, so that
// their dot products are normalised cross-correlations (NCC), insensitive to exposure (intensity)
// and to a common depth offset. A depth cell without any valid pixel takes the mean of the valid
// cells (so it adds nothing to the NCC). Similarity = the mean of the intensity and depth NCCs,
// in [-1, 1]; two views of one place within a few degrees score above 0.8 on TUM fr1 data, while
// views of different parts of one desk score lower (loop_closure.h states the thresholds used).
//
// Computed on the host from the images the caller already has: 0.3 ms at VGA, once per keyframe.
#pragma once

#include <array>

#include "vkslam/kernels/core/image.h"

namespace vkslam {

struct KeyframeSignature {
  static constexpr int kCellsX = 32;
  static constexpr int kCellsY = 24;
  static constexpr int kCells = kCellsX * kCellsY;
  std::array<float, kCells> intensity{};  // zero-mean, unit-norm (all zero for a flat image)
  std::array<float, kCells> depth{};      // zero-mean, unit-norm (all zero without depth relief)
  float valid_depth_fraction = 0.f;       // pixels with depth > 0, of all pixels
};

// Error (kInvalidArgument) when the images differ in size, are smaller than 32 x 24, or
// depth_scale is not finite and > 0.
KeyframeSignature ComputeKeyframeSignature(const RgbImage& rgb, const DepthImageU16& depth,
                                           float depth_scale);

// The mean of the intensity and depth NCCs of a and b, in [-1, 1].
double SignatureSimilarity(const KeyframeSignature& a, const KeyframeSignature& b);

}  // namespace vkslam
