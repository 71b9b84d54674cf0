// Residual rows and their sums into packed normal equations (kernels/core/normal_equations.h),
// shared by the RGB-D (rgbd.glsl) and ICP (icp.glsl) terms, their reduction shaders and CPU
// twins. No buffer access here.
#ifndef VKSLAM_NORMAL_EQUATIONS_GLSL
#define VKSLAM_NORMAL_EQUATIONS_GLSL

#include "normal_equations_layout.h"

// One residual and its Jacobian row with respect to delta = (v, w), the left perturbation of
// T_current_reference (kernels/core/normal_equations.h): j_translation = dr/dv, j_rotation = dr/dw.
// flag: kRowNoCandidate, kRowRejected or kRowResidual (normal_equations_layout.h).
struct ResidualRow {
  vec4 translation_r;  // (dr/dv, r)
  vec4 rotation_flag;  // (dr/dw, flag)
};

ResidualRow NoResidual(float flag) {
  ResidualRow row;
  row.translation_r = vec4(0.0f);
  row.rotation_flag = vec4(0.0f, 0.0f, 0.0f, flag);
  return row;
}

// dr/ddelta = a^T [I, -[q]x] = (a, q x a) for a residual whose derivative with respect to the
// warped point q is a.
ResidualRow RowFromPointDerivative(vec3 a, vec3 q, float r) {
  ResidualRow row;
  row.translation_r = vec4(a, r);
  row.rotation_flag = vec4(cross(q, a), kRowResidual);
  return row;
}

NormalSums ZeroSums() {
  NormalSums s;
  s.s0 = vec4(0.0f);
  s.s1 = vec4(0.0f);
  s.s2 = vec4(0.0f);
  s.s3 = vec4(0.0f);
  s.s4 = vec4(0.0f);
  s.s5 = vec4(0.0f);
  s.s6 = vec4(0.0f);
  s.s7 = vec4(0.0f);
  return s;
}

NormalSums AddSums(NormalSums a, NormalSums b) {
  NormalSums s;
  s.s0 = a.s0 + b.s0;
  s.s1 = a.s1 + b.s1;
  s.s2 = a.s2 + b.s2;
  s.s3 = a.s3 + b.s3;
  s.s4 = a.s4 + b.s4;
  s.s5 = a.s5 + b.s5;
  s.s6 = a.s6 + b.s6;
  s.s7 = a.s7 + b.s7;
  return s;
}

// Adds residual row `row` with weight w and cost 2 rho (the term's robust loss); rows with a
// flag other than kRowResidual only move the candidate count.
NormalSums AddResidual(NormalSums s, ResidualRow row, float w, float cost) {
  float used = row.rotation_flag.w == kRowResidual ? 1.0f : 0.0f;
  float candidate = row.rotation_flag.w > kRowNoCandidate ? 1.0f : 0.0f;
  float ww = w * used;
  vec3 a = vec3(row.translation_r);
  vec3 b = vec3(row.rotation_flag);
  float r = row.translation_r.w;
  vec3 wa = ww * a;
  vec3 wb = ww * b;
  s.s0 = s.s0 + vec4(wa.x * a.x, wa.x * a.y, wa.x * a.z, wa.x * b.x);
  s.s1 = s.s1 + vec4(wa.x * b.y, wa.x * b.z, wa.y * a.y, wa.y * a.z);
  s.s2 = s.s2 + vec4(wa.y * b.x, wa.y * b.y, wa.y * b.z, wa.z * a.z);
  s.s3 = s.s3 + vec4(wa.z * b.x, wa.z * b.y, wa.z * b.z, wb.x * b.x);
  s.s4 = s.s4 + vec4(wb.x * b.y, wb.x * b.z, wb.y * b.y, wb.y * b.z);
  s.s5 = s.s5 + vec4(wb.z * b.z, wa.x * r, wa.y * r, wa.z * r);
  s.s6 = s.s6 + vec4(wb.x * r, wb.y * r, wb.z * r, used * cost);
  s.s7 = s.s7 + vec4(used, candidate, 0.0f, 0.0f);
  return s;
}

#endif
