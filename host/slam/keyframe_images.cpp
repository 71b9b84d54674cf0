// Half-resolution keyframe images (keyframe_images.h).
#include "vkslam/host/slam/keyframe_images.h"

#include <algorithm>
#include <string>

#include "vkslam/engine/error.h"

namespace vkslam {

KeyframeImages HalfResolution(const RgbImage& rgb, const DepthImageU16& depth,
                              const PinholeIntrinsics& intrinsics, float max_depth_jump_ratio) {
  if (rgb.width != depth.width || rgb.height != depth.height || rgb.width < 2 || rgb.height < 2 ||
      rgb.data.size() != size_t(rgb.width) * rgb.height || depth.data.size() != rgb.data.size()) {
    ThrowInvalidArgument("HalfResolution: colour " + std::to_string(rgb.width) + "x" +
                         std::to_string(rgb.height) + " and depth " + std::to_string(depth.width) +
                         "x" + std::to_string(depth.height) +
                         " must have one size of at least 2x2 with all pixels");
  }
  KeyframeImages out;
  const int w = rgb.width / 2, h = rgb.height / 2;
  out.rgb = RgbImage(w, h);
  out.depth = DepthImageU16(w, h);
  out.intrinsics = intrinsics.AtLevel(1);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const Rgb8 c[4] = {rgb.at(2 * u, 2 * v), rgb.at(2 * u + 1, 2 * v), rgb.at(2 * u, 2 * v + 1),
                         rgb.at(2 * u + 1, 2 * v + 1)};
      out.rgb.at(u, v) = {uint8_t((c[0].r + c[1].r + c[2].r + c[3].r + 2) / 4),
                          uint8_t((c[0].g + c[1].g + c[2].g + c[3].g + 2) / 4),
                          uint8_t((c[0].b + c[1].b + c[2].b + c[3].b + 2) / 4)};
      const uint16_t d[4] = {depth.at(2 * u, 2 * v), depth.at(2 * u + 1, 2 * v),
                             depth.at(2 * u, 2 * v + 1), depth.at(2 * u + 1, 2 * v + 1)};
      uint16_t nearest = 0;
      for (uint16_t z : d) {
        if (z > 0 && (nearest == 0 || z < nearest)) nearest = z;
      }
      uint32_t sum = 0, n = 0;
      for (uint16_t z : d) {
        if (z > 0 && float(z - nearest) <= max_depth_jump_ratio * float(nearest)) sum += z, ++n;
      }
      out.depth.at(u, v) = n > 0 ? uint16_t((sum + n / 2) / n) : uint16_t(0);
    }
  }
  return out;
}

}  // namespace vkslam
