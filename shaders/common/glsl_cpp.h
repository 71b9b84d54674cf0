// Restricted GLSL that also compiles as C++ (see STYLE.md): files under shaders/common/ are
// included by the shaders and, inside `namespace vkslam::shader { using namespace glm; }`, by
// the CPU twins. This header gives C++ the few GLSL spellings glm lacks. GLSL never sees it.
#pragma once

#include <glm/glm.hpp>

#include <cmath>

namespace vkslam::shader {
using namespace glm;
// glm's scalar abs is a compare-and-select, which GCC's vectorizer sometimes rejects; fabs is a
// sign-bit clear with the same result.
inline float abs(float x) { return std::fabs(x); }
// GLSL's reinterpret casts.
inline float uintBitsToFloat(uint bits) {
  float f;
  static_assert(sizeof(f) == sizeof(bits));
  __builtin_memcpy(&f, &bits, sizeof(f));
  return f;
}
}  // namespace vkslam::shader
