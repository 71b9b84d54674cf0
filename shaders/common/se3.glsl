// The rigid transform of a point or direction by Se3Rows (se3_layout.h), shared by every shader
// and CPU twin that warps points. Each component is dot(row.xyz, p) (+ t): products summed x,
// y, z left to right, which the CPU twins reproduce bit for bit.
#ifndef VKSLAM_SE3_GLSL
#define VKSLAM_SE3_GLSL

#include "se3_layout.h"

// R p + t.
vec3 TransformPoint(Se3Rows T, vec3 p) {
  return vec3(dot(vec3(T.row0), p) + T.row0.w, dot(vec3(T.row1), p) + T.row1.w,
              dot(vec3(T.row2), p) + T.row2.w);
}

// R n (directions, normals).
vec3 RotateVector(Se3Rows T, vec3 n) {
  return vec3(dot(vec3(T.row0), n), dot(vec3(T.row1), n), dot(vec3(T.row2), n));
}

// R as a matrix (GLSL matrices are column-major: the transpose of the rows' matrix).
mat3 RotationOf(Se3Rows T) {
  return transpose(mat3(vec3(T.row0), vec3(T.row1), vec3(T.row2)));
}

#endif
