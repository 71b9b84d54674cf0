// Colour overlays of a plane label image for viewing (used by `vkslam planes`).
//
// Images follow kernels/core/image.h: row-major, pixel (u, v) at data[v * width + u]. Labels are
// uint16 with 0 = "no plane" (host/planes/plane_extraction.h's convention).
#pragma once

#include <cstdint>

#include "vkslam/host/io/image_io.h"
#include "vkslam/kernels/core/image.h"

namespace vkslam {
namespace tools {

// A distinct, fully saturated colour for `label` >= 1: hues step by the golden angle
// (137.5 degrees) so consecutive labels differ strongly; value alternates 1.0 / 0.75 every
// fourth label. Deterministic; label 0 gives black.
Rgb8 LabelColour(uint16_t label);

// A grey rendering of depth for a background when there is no colour image: valid depth
// (value != 0) maps linearly from the 1st percentile (near, 230) to the 99th (far, 60), with
// values outside that range clamped; invalid pixels are black. r = g = b.
RgbImage DepthToGrey(const DepthImageU16& depth);

// out = (1 - alpha) * background + alpha * LabelColour(label) where label != 0, background
// elsewhere; then pixels with label != 0 whose 4-neighbour (inside the image) carries a
// different label are multiplied by `boundary_gain` (darker boundaries). alpha and
// boundary_gain are clamped to [0, 1].
// Throws Error (kInvalidArgument) when the sizes of background and labels differ or an image
// is empty.
RgbImage BlendLabels(const RgbImage& background, const Image<uint16_t>& labels,
                     float alpha = 0.55f, float boundary_gain = 0.35f);

}  // namespace tools
}  // namespace vkslam
