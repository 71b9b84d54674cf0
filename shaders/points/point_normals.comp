#version 450
// k-NN PCA normals and GICP covariances (kernels/points/point_normals.h), one invocation per point.
// Binding 0: points (vec4, w unused); 1: neighbour indices (int32, N x k row-major, -1 padded);
// 2: normals (vec4: n, curvature); 3: covariances (2 vec4 per point). Each output is written
// only when its bit is set in p.size.w. Push: PointNormalsPush. Dispatch: 1-D over N, folded
// into rows of gl_NumWorkGroups.x groups (more than 65535 groups go to y).
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/point_normals.glsl"
layout(std430, binding = 0) readonly buffer Points { vec4 points[]; };
layout(std430, binding = 1) readonly buffer Neighbours { int neighbours[]; };
layout(std430, binding = 2) writeonly buffer Normals { vec4 normals[]; };
layout(std430, binding = 3) writeonly buffer Covariances { vec4 covariances[]; };
layout(push_constant) uniform Push { PointNormalsPush p; };

void main() {
  int i = int(FoldedIndex());
  int n = p.size.x;
  int k = p.size.y;
  if (i >= n) return;
  vec3 centre = points[i].xyz;
  NeighbourMean mean = EmptyMean();
  for (int j = 0; j < k; ++j) {
    int index = neighbours[i * k + j];
    bool usable = NeighbourUsable(index, n);
    mean = AddToMean(mean, centre, points[usable ? index : i].xyz, Flag(usable));
  }
  vec3 offset = MeanOffset(mean);
  NeighbourScatter scatter = EmptyScatter();
  for (int j = 0; j < k; ++j) {
    int index = neighbours[i * k + j];
    bool usable = NeighbourUsable(index, n);
    scatter = AddToScatter(scatter, centre, offset, points[usable ? index : i].xyz, Flag(usable));
  }
  PointNormalResult r = PointNormalFromScatter(scatter, mean.count, centre, p);
  if ((p.size.w & VKSLAM_POINT_NORMALS_WRITE_NORMALS) != 0) normals[i] = r.normal;
  if ((p.size.w & VKSLAM_POINT_NORMALS_WRITE_COVARIANCES) != 0) {
    covariances[2 * i] = r.covariance0;
    covariances[2 * i + 1] = r.covariance1;
  }
}
