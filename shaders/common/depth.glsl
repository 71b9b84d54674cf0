// Depth conversion and validity shared by every depth kernel (unprojection: camera.glsl).
#ifndef VKSLAM_DEPTH_GLSL
#define VKSLAM_DEPTH_GLSL

// 1 where b holds, else 0. Flags are combined with min (and) and max (or) instead of && and ||,
// which GCC cannot vectorize when they mix comparisons; GLSL compiles both forms alike.
float Flag(bool b) { return b ? 1.0f : 0.0f; }

// True for a measured depth inside [min_m, max_m]. Written with ordered comparisons only, so a
// NaN or an infinity (float input) is unusable on both backends without isnan().
bool DepthUsable(float z, float min_m, float max_m) {
  return min(Flag(z > 0.0f), min(Flag(z >= min_m), Flag(z <= max_m))) > 0.0f;
}

// Raw input word to metres: uint16 sensor units (raw * inv_scale) or float bits. Unusable
// depths become 0, the one invalid value every later kernel tests for.
float SanitizedDepth(uint raw, int input_is_float, float inv_scale, vec2 range) {
  float z = input_is_float != 0 ? uintBitsToFloat(raw) : float(raw) * inv_scale;
  return DepthUsable(z, range.x, range.y) ? z : 0.0f;
}

// A neighbour depth belongs to the centre's surface: measured and within a depth-relative
// distance of the centre (sanitized depths: 0 = unusable). With max_jump_ratio < 1 (checked by
// every caller) an unusable neighbour (0) always fails the distance test, so no separate
// "measured" test is needed; one comparison keeps the CPU loop vectorizable.
bool SameSurface(float z_centre, float z_neighbour, float max_jump_ratio) {
  return abs(z_neighbour - z_centre) <= max_jump_ratio * z_centre;
}

// Depth-aware 2x2 reduction (pyramid.h): the mean of the block's depths that lie within
// max_jump_ratio * z_near of its nearest depth z_near; 0 if the block has none.
float DownsampleDepthBlock(float z00, float z10, float z01, float z11, float max_jump_ratio) {
  float none = 3.0e38f;
  float z_near = min(min(z00 > 0.0f ? z00 : none, z10 > 0.0f ? z10 : none),
                     min(z01 > 0.0f ? z01 : none, z11 > 0.0f ? z11 : none));
  bool ok00 = SameSurface(z_near, z00, max_jump_ratio);
  bool ok10 = SameSurface(z_near, z10, max_jump_ratio);
  bool ok01 = SameSurface(z_near, z01, max_jump_ratio);
  bool ok11 = SameSurface(z_near, z11, max_jump_ratio);
  float sum = (ok00 ? z00 : 0.0f) + (ok10 ? z10 : 0.0f) + (ok01 ? z01 : 0.0f) + (ok11 ? z11 : 0.0f);
  float count = (ok00 ? 1.0f : 0.0f) + (ok10 ? 1.0f : 0.0f) + (ok01 ? 1.0f : 0.0f) +
                (ok11 ? 1.0f : 0.0f);
  return count > 0.0f ? sum / count : 0.0f;
}

#endif
