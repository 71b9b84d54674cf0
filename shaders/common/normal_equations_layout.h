// Buffer and push-constant layouts of the normal-equation reductions shared by dense RGB-D
// alignment and ICP (normal_equations.glsl, normal_equations_finish.comp), shared by GLSL and C++
// (std430: vec4 / ivec4 members only; static_asserts in kernels/core/normal_equations_internal.h).
#ifndef VKSLAM_NORMAL_EQUATIONS_LAYOUT_H
#define VKSLAM_NORMAL_EQUATIONS_LAYOUT_H

// A residual row's flag (ResidualRow::rotation_flag.w in normal_equations.glsl).
const float kRowNoCandidate = 0.0f;  // no residual: not a candidate (e.g. no depth)
const float kRowRejected = 1.0f;     // a candidate rejected (no match, outside the image)
const float kRowResidual = 2.0f;     // a residual that enters the sums

// The packed normal equations of kernels/core/normal_equations.h: the 21 upper-triangular
// entries of H row by row, the 6 of g, the cost, the residual count and the candidate count, as
// 8 vec4 (32 floats; UnpackNormalSums in kernels/core/normal_equations_internal.h reads them).
struct NormalSums {
  vec4 s0;  // H00 H01 H02 H03
  vec4 s1;  // H04 H05 H11 H12
  vec4 s2;  // H13 H14 H15 H22
  vec4 s3;  // H23 H24 H25 H33
  vec4 s4;  // H34 H35 H44 H45
  vec4 s5;  // H55 g0 g1 g2
  vec4 s6;  // g3 g4 g5 cost
  vec4 s7;  // residuals, candidates, 0, 0
};

// The per-group reductions' shape (ReducePush::counts, IcpPush::counts have the same meaning);
// normal_equations_finish.comp sums counts.z partials.
struct ReduceCountsPush {
  ivec4 counts;  // items, items per group, groups, unused
};

#endif
