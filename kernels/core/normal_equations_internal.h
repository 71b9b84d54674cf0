// Internal: the C++ side of the packed normal equations that the RGB-D and ICP reductions share
// (shaders/common/normal_equations.glsl): the layout, and its unpacking into NormalEquations.
#pragma once

#include <cstddef>

#include "vkslam/kernels/core/normal_equations.h"
#include "vkslam/shaders/common/glsl_cpp.h"

namespace vkslam {
namespace shader {
#include "vkslam/shaders/common/normal_equations_layout.h"
static_assert(sizeof(NormalSums) == 128 && offsetof(NormalSums, s7) == 112);
static_assert(sizeof(ReduceCountsPush) == 16);
}  // namespace shader

namespace internal {

// Floats of one NormalSums.
constexpr int kNormalSumsFloats = 32;
static_assert(sizeof(shader::NormalSums) == kNormalSumsFloats * sizeof(float));

// The packed sums (NormalSums order, as doubles or as the device's floats) as NormalEquations;
// entries 30 and 31 are the term's own (ICP: the inlier distance sum) and are not read.
NormalEquations UnpackNormalSums(const double* sums);
NormalEquations UnpackNormalSums(const float* sums);

// total[0..31] += s, in NormalSums order, each float widened to double.
void AddNormalSums(const shader::NormalSums& s, double* total);

}  // namespace internal
}  // namespace vkslam
