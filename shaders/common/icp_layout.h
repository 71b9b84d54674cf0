// Push-constant layout of icp_reduce.comp (kernels/icp/icp_terms.h), shared by GLSL and C++
// (std430: vec4 / ivec4 members only, each at a 16-byte offset).
#ifndef VKSLAM_ICP_LAYOUT_H
#define VKSLAM_ICP_LAYOUT_H

struct IcpPush {
  vec4 rotation_row0;  // T_target_source as three rows (R | t)
  vec4 rotation_row1;
  vec4 rotation_row2;
  ivec4 counts;        // source points, points per group, groups, unused
  ivec4 mode;          // metric (0 point-to-point, 1 point-to-plane, 2 GICP), loss (0 L2,
                       // 1 Huber, 2 Cauchy, 3 Tukey), normal test on (1) / off (0), unused
  vec4 limits;         // loss scale k (residual units), accepted distance^2 (m^2), cos(max
                       // normal angle), cost of a source point without an accepted pair (m^2)
};

#endif
