#version 450
// ICP normal equations (kernels/icp/icp_terms.h): each group takes a contiguous block of counts.y
// source points, builds each point's pair term (common/icp.glsl) with its correspondence and
// reduces the block to one NormalSums in a fixed order and tree (normal_equations_finish sums
// the groups). Bindings: 0 source points, 1 source normals, 2 source covariances (2 vec4 per
// point), 3 target points, 4 target normals, 5 target covariances, 6 correspondences (int,
// -1 none), 7 partials. Push: IcpPush (its mode.x and mode.z equal to specialization constants
// 3 and 4). Dispatch: counts.z groups of wg.x invocations.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "common/icp.glsl"
layout(std430, binding = 0) readonly buffer SourcePoints { vec4 source_points[]; };
layout(std430, binding = 1) readonly buffer SourceNormals { vec4 source_normals[]; };
layout(std430, binding = 2) readonly buffer SourceCovariances { vec4 source_covariances[]; };
layout(std430, binding = 3) readonly buffer TargetPoints { vec4 target_points[]; };
layout(std430, binding = 4) readonly buffer TargetNormals { vec4 target_normals[]; };
layout(std430, binding = 5) readonly buffer TargetCovariances { vec4 target_covariances[]; };
layout(std430, binding = 6) readonly buffer Pairs { int pairs[]; };
layout(std430, binding = 7) writeonly buffer Partials { NormalSums partials[]; };
layout(push_constant) uniform Push { IcpPush push; };
// The metric (push.mode.x) and the normal test (push.mode.z) as compile-time values, so that
// each pipeline keeps only its metric's arithmetic.
layout(constant_id = 3) const int kMetric = kIcpPointToPlane;
layout(constant_id = 4) const int kNormalTest = 0;
shared NormalSums sums[gl_WorkGroupSize.x];

void main() {
  IcpPush u = push;
  u.mode.x = kMetric;
  u.mode.z = kNormalTest;
  int t = int(gl_LocalInvocationID.x);
  int group_size = int(gl_WorkGroupSize.x);
  int begin = int(gl_WorkGroupID.x) * u.counts.y;
  int end = min(begin + u.counts.y, u.counts.x);
  bool normals = u.mode.x == kIcpPointToPlane || u.mode.z == 1;
  bool gicp = u.mode.x == kIcpGicp;
  NormalSums sum = ZeroSums();
  for (int i = begin + t; i < end; i += group_size) {
    int j = pairs[i];
    bool found = j >= 0;
    int jj = found ? j : 0;
    vec3 n_source = u.mode.z == 1 ? vec3(source_normals[i]) : vec3(0.0f);
    vec3 n_target = normals && found ? vec3(target_normals[jj]) : vec3(0.0f);
    mat3 c_source = mat3(0.0f);
    mat3 c_target = mat3(0.0f);
    if (gicp && found) {
      c_source = SymmetricFromPacked(source_covariances[2 * i], source_covariances[2 * i + 1]);
      c_target = SymmetricFromPacked(target_covariances[2 * jj], target_covariances[2 * jj + 1]);
    }
    IcpPair pair = IcpPairTerm(vec3(source_points[i]), n_source, c_source,
                               vec3(target_points[jj]), n_target, c_target, found, u);
    sum = AddIcpPair(sum, pair);
  }
  sums[t] = sum;
  barrier();
  for (int stride = group_size / 2; stride > 0; stride /= 2) {
    if (t < stride) sums[t] = AddSums(sums[t], sums[t + stride]);
    barrier();
  }
  if (t == 0) partials[gl_WorkGroupID.x] = sums[0];
}
