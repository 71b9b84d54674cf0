#include "vkslam/kernels/core/shader_packing_internal.h"

namespace vkslam::internal {

shader::Se3Rows PackSe3Rows(const Eigen::Matrix4f& T) {
  shader::Se3Rows rows;
  rows.row0 = shader::vec4(T(0, 0), T(0, 1), T(0, 2), T(0, 3));
  rows.row1 = shader::vec4(T(1, 0), T(1, 1), T(1, 2), T(1, 3));
  rows.row2 = shader::vec4(T(2, 0), T(2, 1), T(2, 2), T(2, 3));
  return rows;
}

shader::Se3Rows PackSe3Rows(const Eigen::Isometry3d& T) {
  return PackSe3Rows(Eigen::Matrix4f(T.matrix().cast<float>()));
}

shader::CameraLayout PackCamera(const PinholeIntrinsics& k) {
  shader::CameraLayout camera;
  camera.intrinsics = shader::vec4(k.fx, k.fy, k.cx, k.cy);
  camera.inverse_focal = shader::vec4(1.0f / k.fx, 1.0f / k.fy, 0.0f, 0.0f);
  return camera;
}

}  // namespace vkslam::internal
