// Projection and back-projection of the camera model (camera_layout.h), shared by every shader
// and CPU twin that maps between pixels and camera points: unprojection multiplies by the
// host-rounded inverse focal lengths (a product is correctly rounded on every device, a
// division need not be), so both backends give the same bits.
#ifndef VKSLAM_CAMERA_GLSL
#define VKSLAM_CAMERA_GLSL

#include "camera_layout.h"

// Pixel (u, v) of camera point q (q.z > 0).
vec2 Project(CameraLayout camera, vec3 q) {
  float inv_z = 1.0f / q.z;
  return vec2(camera.intrinsics.x * q.x * inv_z + camera.intrinsics.z,
              camera.intrinsics.y * q.y * inv_z + camera.intrinsics.w);
}

// Camera point of pixel centre uv at depth z (z = 0 gives the origin).
vec3 Unproject(CameraLayout camera, vec2 uv, float z) {
  return vec3((uv.x - camera.intrinsics.z) * z * camera.inverse_focal.x,
              (uv.y - camera.intrinsics.w) * z * camera.inverse_focal.y, z);
}

// The focal lengths (fx, fy) (pixels): the projection's derivative is
// dpi/dq = [fx / z, 0, -fx x / z^2; 0, fy / z, -fy y / z^2].
vec2 FocalLengths(CameraLayout camera) {
  return vec2(camera.intrinsics.x, camera.intrinsics.y);
}

#endif
