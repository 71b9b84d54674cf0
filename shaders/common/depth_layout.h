// Push-constant layouts of the depth kernels, shared by GLSL and C++ (std430 scalar rules:
// vec4 at 16-byte alignment first, then 8-byte ivec2/vec2, then scalars).
#ifndef VKSLAM_DEPTH_LAYOUT_H
#define VKSLAM_DEPTH_LAYOUT_H

// depth_to_metres.comp
struct DepthConvertPush {
  ivec2 size;             // width, height in pixels
  vec2 depth_range;       // usable depth [min, max] in metres
  float inv_depth_scale;  // metres per sensor unit (uint16 input)
  int input_is_float;     // 1: input words are float metres; 0: packed uint16 pairs
  int pad0;
  int pad1;
};

// depth_downsample.comp
struct DownsamplePush {
  ivec2 in_size;
  ivec2 out_size;
  float max_depth_jump_ratio;
  int pad0;
  int pad1;
  int pad2;
};

#endif
