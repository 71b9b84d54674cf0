#include "vkslam/kernels/core/normal_equations_internal.h"

namespace vkslam::internal {

NormalEquations UnpackNormalSums(const double* s) {
  NormalEquations e;
  int k = 0;
  for (int r = 0; r < 6; ++r) {
    for (int c = r; c < 6; ++c) {
      e.H(r, c) = e.H(c, r) = s[k++];
    }
  }
  for (int r = 0; r < 6; ++r) e.g(r) = s[k++];
  e.cost = s[k++];
  e.count = int64_t(s[k++]);
  e.candidates = int64_t(s[k++]);
  return e;
}

NormalEquations UnpackNormalSums(const float* sums) {
  double values[kNormalSumsFloats];
  for (int k = 0; k < kNormalSumsFloats; ++k) values[k] = double(sums[k]);
  return UnpackNormalSums(values);
}

void AddNormalSums(const shader::NormalSums& s, double* total) {
  const shader::vec4 parts[8] = {s.s0, s.s1, s.s2, s.s3, s.s4, s.s5, s.s6, s.s7};
  for (int k = 0; k < 8; ++k) {
    for (int c = 0; c < 4; ++c) total[4 * k + c] += double(parts[k][c]);
  }
}

}  // namespace vkslam::internal
