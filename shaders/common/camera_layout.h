// The camera model as the shaders take it, shared by GLSL and C++ (std430: vec4 members at
// 16-byte offsets; packed from PinholeIntrinsics by PackCamera in
// kernels/core/shader_packing_internal.h, static_asserts there).
#ifndef VKSLAM_CAMERA_LAYOUT_H
#define VKSLAM_CAMERA_LAYOUT_H

// Pinhole today (kernels/core/camera.h: pixels (u, v) = (column, row), camera frame x right,
// y down, z forward). A further model appends its parameters after these members and keeps
// their meaning, so Project / Unproject in camera.glsl stay the seam every kernel calls.
struct CameraLayout {
  vec4 intrinsics;     // fx, fy, cx, cy (pixels)
  vec4 inverse_focal;  // 1 / fx, 1 / fy (1/pixels, rounded once on the host), unused x2
};

#endif
