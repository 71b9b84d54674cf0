// Push-constant layout of icp_reduce.comp (kernels/icp/icp_terms.h), shared by GLSL and C++
// (std430: vec4 / ivec4 members only, each at a 16-byte offset).
#ifndef VKSLAM_ICP_LAYOUT_H
#define VKSLAM_ICP_LAYOUT_H

#include "robust_loss_layout.h"
#include "se3_layout.h"

// IcpPush::mode.x, the metric (IcpMetric's order; static_asserts in icp_terms_backends.h).
const int kIcpPointToPoint = 0;
const int kIcpPointToPlane = 1;
const int kIcpGicp = 2;

struct IcpPush {
  Se3Rows T_target_source;
  ivec4 counts;        // source points, points per group, groups, unused
  ivec4 mode;  // metric (kIcp*), loss (kRobust*, robust_loss_layout.h), normal test on (1) / off
               // (0), unused
  vec4 limits;         // loss scale k (residual units), accepted distance^2 (m^2), cos(max
                       // normal angle), cost of a source point without an accepted pair (m^2)
};

#endif
