// Pinhole camera model.
//
// Pixel coordinates are (u, v) = (column, row) with (0, 0) the centre of the top-left pixel.
// Camera frame: x right, y down, z forward (optical axis), metres. A pixel (u, v) with depth z
// unprojects to ((u - cx) z / fx, (v - cy) z / fy, z).
#pragma once

#include <string>

namespace vkslam {

struct PinholeIntrinsics {
  float fx = 0.f;  // focal lengths in pixels, > 0
  float fy = 0.f;
  float cx = 0.f;  // principal point in pixels
  float cy = 0.f;

  // Throws Error (kInvalidArgument) naming the field when fx/fy are not finite and > 0 or
  // cx/cy are not finite.
  void Validate() const;

  // Intrinsics of pyramid level `level` built by 2x2 downsampling: f / 2^l and
  // c' = (c + 0.5) / 2 - 0.5 per level (pixel centres stay consistent).
  PinholeIntrinsics AtLevel(int level) const;

  // Parses "fx,fy,cx,cy"; throws Error (kInvalidArgument) otherwise.
  static PinholeIntrinsics Parse(const std::string& text);
};

// TUM RGB-D freiburg1 Kinect (the intrinsics the TUM benchmark publishes for fr1).
inline PinholeIntrinsics TumFreiburg1Intrinsics() { return {517.3f, 516.5f, 318.6f, 255.3f}; }

}  // namespace vkslam
