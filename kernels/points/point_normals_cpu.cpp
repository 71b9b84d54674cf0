// CPU twin of point_normals.comp: the same per-point functions from
// shaders/common/point_normals.glsl, in the shader's order of operations, over the points with
// OpenMP (static schedule: every point costs the same 2 k neighbour reads).
#include <cstdint>

#include "vkslam/kernels/points/point_kernels_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/point_normals.glsl"
}  // namespace
}  // namespace shader

namespace internal {
void PointNormalsCpu(const Eigen::Vector3f* points, const int32_t* neighbours,
                     const shader::PointNormalsPush& push, int threads, Eigen::Vector4f* normals,
                     Eigen::Vector4f* covariances) {
  using shader::vec3;
  const shader::PointNormalsPush p = push;
  const int n = p.size.x;
  const int k = p.size.y;
  const bool write_normals = normals != nullptr && (p.size.w & VKSLAM_POINT_NORMALS_WRITE_NORMALS);
  const bool write_covariances =
      covariances != nullptr && (p.size.w & VKSLAM_POINT_NORMALS_WRITE_COVARIANCES);
  auto point = [points](int i) { return vec3(points[i].x(), points[i].y(), points[i].z()); };
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int i = 0; i < n; ++i) {
    const int32_t* row = neighbours + int64_t(i) * k;
    const vec3 centre = point(i);
    shader::NeighbourMean mean = shader::EmptyMean();
    for (int j = 0; j < k; ++j) {
      const bool usable = shader::NeighbourUsable(row[j], n);
      mean = shader::AddToMean(mean, centre, point(usable ? row[j] : i), shader::Flag(usable));
    }
    const vec3 offset = shader::MeanOffset(mean);
    shader::NeighbourScatter scatter = shader::EmptyScatter();
    for (int j = 0; j < k; ++j) {
      const bool usable = shader::NeighbourUsable(row[j], n);
      scatter = shader::AddToScatter(scatter, centre, offset, point(usable ? row[j] : i),
                                     shader::Flag(usable));
    }
    const shader::PointNormalResult r =
        shader::PointNormalFromScatter(scatter, mean.count, centre, p);
    if (write_normals) normals[i] << r.normal.x, r.normal.y, r.normal.z, r.normal.w;
    if (write_covariances) {
      covariances[2 * int64_t(i)] << r.covariance0.x, r.covariance0.y, r.covariance0.z,
          r.covariance0.w;
      covariances[2 * int64_t(i) + 1] << r.covariance1.x, r.covariance1.y, r.covariance1.z,
          r.covariance1.w;
    }
  }
}

}  // namespace internal
}  // namespace vkslam
