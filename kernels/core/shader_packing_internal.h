// Internal: the one place C++ fills the shared shader layouts of shaders/common/ (the rigid
// transform, the camera) from host types, so every kernel hands the shaders and CPU twins the same
// floats.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>

#include "vkslam/kernels/core/camera.h"
#include "vkslam/shaders/common/glsl_cpp.h"

namespace vkslam {
namespace shader {
#include "vkslam/shaders/common/camera_layout.h"
#include "vkslam/shaders/common/se3_layout.h"
static_assert(sizeof(CameraLayout) == 32 && offsetof(CameraLayout, inverse_focal) == 16);
static_assert(sizeof(Se3Rows) == 48 && offsetof(Se3Rows, row1) == 16 &&
              offsetof(Se3Rows, row2) == 32);
}  // namespace shader

namespace internal {

// T's top three rows as Se3Rows (any 4x4 whose rows the shader applies to (p, 1)).
shader::Se3Rows PackSe3Rows(const Eigen::Matrix4f& T);
// T rounded to float first (then as above).
shader::Se3Rows PackSe3Rows(const Eigen::Isometry3d& T);

// The intrinsics and their inverse focal lengths (rounded once, in float).
shader::CameraLayout PackCamera(const PinholeIntrinsics& k);

}  // namespace internal
}  // namespace vkslam
