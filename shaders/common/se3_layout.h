// The rigid transform as the shaders take it, shared by GLSL and C++ (std430: three vec4 at
// 16-byte offsets, 48 bytes; packed from Eigen by PackSe3Rows in
// kernels/core/shader_packing_internal.h).
#ifndef VKSLAM_SE3_LAYOUT_H
#define VKSLAM_SE3_LAYOUT_H

// T_b_a as the three rows of (R | t): row k = (R(k, 0), R(k, 1), R(k, 2), t(k)). Maps a point p
// of frame a to R p + t in frame b (TransformPoint in se3.glsl). NearestPush::motion holds the
// difference of two such matrices in the same layout.
struct Se3Rows {
  vec4 row0;
  vec4 row1;
  vec4 row2;
};

#endif
