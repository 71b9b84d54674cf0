// CPU twin of icp_reduce.comp + normal_equations_finish: the same per-pair math
// (shaders/common/icp.glsl); points split into fixed blocks among OpenMP threads, each block
// summed in float as a shader group does, blocks summed in double in block order.
#include <omp.h>

#include <array>
#include <vector>

#include "vkslam/kernels/icp_terms_backends.h"
#include "vkslam/kernels/rgbd_alignment_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/icp.glsl"
}  // namespace
}  // namespace shader

namespace internal {
namespace {

using shader::vec3;
using shader::vec4;

vec3 Xyz(const Eigen::Vector4f& v) { return vec3(v.x(), v.y(), v.z()); }
vec4 V4(const Eigen::Vector4f& v) { return vec4(v.x(), v.y(), v.z(), v.w()); }

shader::NormalSums SumBlock(const IcpTerm::Storage& s, const shader::IcpPush& u, int begin,
                            int end) {
  const bool normals = u.mode.x == 1 || u.mode.z == 1;
  const bool gicp = u.mode.x == 2;
  shader::NormalSums sum = shader::ZeroSums();
  for (int i = begin; i < end; ++i) {
    const int j = s.pairs[i];
    const bool found = j >= 0;
    const int jj = found ? j : 0;
    const vec3 n_source = u.mode.z == 1 ? Xyz(s.source_normals[i]) : vec3(0.0f);
    const vec3 n_target = normals && found ? Xyz(s.target_normals[jj]) : vec3(0.0f);
    shader::mat3 c_source(0.0f), c_target(0.0f);
    if (gicp && found) {
      c_source = shader::SymmetricFromPacked(V4(s.source_covariances[2 * i]),
                                             V4(s.source_covariances[2 * i + 1]));
      c_target = shader::SymmetricFromPacked(V4(s.target_covariances[2 * jj]),
                                             V4(s.target_covariances[2 * jj + 1]));
    }
    const shader::IcpPair pair =
        shader::IcpPairTerm(Xyz(s.source_points[i]), n_source, c_source,
                            Xyz(s.target_points[jj]), n_target, c_target, found, u);
    sum = shader::AddIcpPair(sum, pair);
  }
  return sum;
}

void AddInto(const shader::NormalSums& s, double* total) {
  const vec4 parts[8] = {s.s0, s.s1, s.s2, s.s3, s.s4, s.s5, s.s6, s.s7};
  for (int k = 0; k < 8; ++k) {
    for (int c = 0; c < 4; ++c) total[4 * k + c] += double(parts[k][c]);
  }
}

}  // namespace

NormalEquations ReduceIcpCpu(const IcpTerm::Storage& s, const shader::IcpPush& push, int threads,
                             double* inlier_d2_sum) {
  const int n = int(s.source_points.size());
  const int blocks = (n + kIcpPointsPerGroup - 1) / kIcpPointsPerGroup;
  std::vector<shader::NormalSums> partial(static_cast<size_t>(blocks));
  // Small clouds are not worth waking the thread team.
  const int team = n >= 8 * kIcpPointsPerGroup ? threads : 1;
#pragma omp parallel for schedule(static) num_threads(team)
  for (int b = 0; b < blocks; ++b) {
    const int begin = b * kIcpPointsPerGroup;
    partial[size_t(b)] = SumBlock(s, push, begin, std::min(n, begin + kIcpPointsPerGroup));
  }
  std::array<double, 32> total{};
  for (const shader::NormalSums& p : partial) AddInto(p, total.data());
  *inlier_d2_sum = total[30];
  return UnpackNormalSums(total.data());
}

}  // namespace internal

float IcpLossWeight(IcpLoss loss, float k, float e2) {
  shader::IcpPush u{};
  u.mode = shader::ivec4(0, int(loss), 0, 0);
  u.limits = shader::vec4(k, 0.0f, 0.0f, 0.0f);
  return shader::IcpLossWeightCost(e2, u).x;
}

}  // namespace vkslam
