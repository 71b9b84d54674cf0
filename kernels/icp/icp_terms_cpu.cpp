// CPU twin of icp_reduce.comp + normal_equations_finish: the same per-pair math
// (shaders/common/icp.glsl); points split into fixed blocks among OpenMP threads, each block
// summed in float as a shader group does, blocks summed in double in block order.
#include <omp.h>

#include <array>
#include <vector>

#include "vkslam/kernels/core/cpu_clones_internal.h"
#include "vkslam/kernels/icp/icp_terms_backends.h"
#include "vkslam/kernels/core/normal_equations_internal.h"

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

// AddIcpPair's sums kept as an 8x8 float outer-product accumulator: entry (i, j) of
// sum (w v) v^T over v = (dr/dv, dr/dw, r, 0) is exactly the products AddResidual adds
// (w a_i) a_j, (w a_i) r, ..., summed in the same order, so the NormalSums are the same bits;
// the columns run as SIMD lanes rather than 32 scalar sums that spill (checked against
// AddIcpPair in the tests: IcpCpuReductionTest.EqualsTheShaderSumsBitForBit).
struct PairSums {
  // outer[c][r] = entry (r, c); plain arrays so that each column is one vector operation of the
  // widest kind the clone of SumBlock has (AVX: all 8 rows at once).
  using Vec8 = float[8];
  float outer[8][8] = {};
  float cost = 0.f, used = 0.f, candidates = 0.f, inlier_d2 = 0.f;

  // m += (w v) v^T, column by column (columns 0..6; row / column 7 stay zero).
  static void AddOuter(float w, const Vec8& v, float (&m)[8][8]) {
    float wv[8];
    for (int r = 0; r < 8; ++r) wv[r] = w * v[r];
    for (int c = 0; c < 7; ++c) {
      for (int r = 0; r < 8; ++r) m[c][r] += wv[r] * v[c];
    }
  }

  static void Row(const shader::ResidualRow& r, Vec8& v) {
    v[0] = r.translation_r.x;
    v[1] = r.translation_r.y;
    v[2] = r.translation_r.z;
    v[3] = r.rotation_flag.x;
    v[4] = r.rotation_flag.y;
    v[5] = r.rotation_flag.z;
    v[6] = r.translation_r.w;
    v[7] = 0.f;
  }

  void Add(const shader::IcpPair& pair) {
    const float used_pair = pair.accepted > 0.0f ? 1.0f : 0.0f;
    const float ww = pair.weight * used_pair;
    float v0[8];
    Row(pair.rows[0], v0);
    AddOuter(ww, v0, outer);
    cost = cost + used_pair * pair.cost;
    used = used + used_pair;
    candidates = candidates + 1.0f;
    if (pair.accepted > 0.0f && pair.row_count == 3) {
      float v1[8], v2[8];
      Row(pair.rows[1], v1);
      Row(pair.rows[2], v2);
      // AddIcpPair sums the two extra rows first, then adds them (AddSums).
      float extra[8][8] = {};
      AddOuter(pair.weight, v1, extra);
      AddOuter(pair.weight, v2, extra);
      for (int c = 0; c < 8; ++c) {
        for (int r = 0; r < 8; ++r) outer[c][r] += extra[c][r];
      }
    } else if (pair.accepted <= 0.0f) {
      cost = cost + pair.cost;
    }
    inlier_d2 = inlier_d2 + pair.inlier_d2;
  }

  shader::NormalSums Sums() const {
    const auto m = [this](int r, int c) { return outer[c][r]; };
    shader::NormalSums s;
    s.s0 = vec4(m(0, 0), m(0, 1), m(0, 2), m(0, 3));
    s.s1 = vec4(m(0, 4), m(0, 5), m(1, 1), m(1, 2));
    s.s2 = vec4(m(1, 3), m(1, 4), m(1, 5), m(2, 2));
    s.s3 = vec4(m(2, 3), m(2, 4), m(2, 5), m(3, 3));
    s.s4 = vec4(m(3, 4), m(3, 5), m(4, 4), m(4, 5));
    s.s5 = vec4(m(5, 5), m(0, 6), m(1, 6), m(2, 6));
    s.s6 = vec4(m(3, 6), m(4, 6), m(5, 6), cost);
    s.s7 = vec4(used, candidates, inlier_d2, 0.0f);
    return s;
  }
};

// Point-to-plane pair terms (IcpPairTerm with metric 1, no normal test) of the eight source
// points from i on, computed across the eight at once: IcpPairTerm's operations in its order
// (TransformPoint's and dot's sums left to right, cross's products), lane by lane, so the same
// values; the loss, which may call log, stays IcpLossWeightCost per pair. Checked with the
// other instantiations in IcpCpuReductionTest.EqualsTheShaderSumsBitForBit.
inline void PointToPlanePairs8(const IcpTerm::Storage& s, const shader::IcpPush& u, int i,
                               shader::IcpPair* out) {
  using Lanes = Eigen::Array<float, 8, 1>;
  Lanes px, py, pz, sx, sy, sz, nx, ny, nz;
  bool found[8];
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector4f& p = s.source_points[size_t(i + k)];
    const int j = s.pairs[size_t(i + k)];
    found[k] = j >= 0;
    const Eigen::Vector4f& t = s.target_points[size_t(found[k] ? j : 0)];
    const Eigen::Vector4f& n = s.target_normals[size_t(found[k] ? j : 0)];
    px[k] = p.x(), py[k] = p.y(), pz[k] = p.z();
    sx[k] = t.x(), sy[k] = t.y(), sz[k] = t.z();
    nx[k] = n.x(), ny[k] = n.y(), nz[k] = n.z();
  }
  const shader::vec4 r0 = u.T_target_source.row0, r1 = u.T_target_source.row1,
                     r2 = u.T_target_source.row2;
  const Lanes qx = ((r0.x * px + r0.y * py) + r0.z * pz) + r0.w;
  const Lanes qy = ((r1.x * px + r1.y * py) + r1.z * pz) + r1.w;
  const Lanes qz = ((r2.x * px + r2.y * py) + r2.z * pz) + r2.w;
  const Lanes dx = qx - sx, dy = qy - sy, dz = qz - sz;
  const Lanes d2 = (dx * dx + dy * dy) + dz * dz;
  const Lanes r = (nx * dx + ny * dy) + nz * dz;
  const Lanes cx = qy * nz - ny * qz, cy = qz * nx - nz * qx, cz = qx * ny - nx * qy;
  const Lanes e2 = r * r;
  for (int k = 0; k < 8; ++k) {
    shader::IcpPair& pair = out[k];
    pair.rows[0] = shader::NoResidual(shader::kRowRejected);
    pair.rows[1] = shader::NoResidual(shader::kRowNoCandidate);
    pair.rows[2] = shader::NoResidual(shader::kRowNoCandidate);
    pair.row_count = 1;
    pair.weight = 0.0f;
    pair.cost = u.limits.w;
    pair.accepted = 0.0f;
    pair.inlier_d2 = 0.0f;
    if (!found[k] || !(d2[k] <= u.limits.y)) continue;
    pair.rows[0].translation_r = shader::vec4(nx[k], ny[k], nz[k], r[k]);
    pair.rows[0].rotation_flag = shader::vec4(cx[k], cy[k], cz[k], shader::kRowResidual);
    const shader::vec2 wc = shader::IcpLossWeightCost(e2[k], u);
    pair.weight = wc.x;
    pair.cost = wc.y;
    pair.accepted = 1.0f;
    pair.inlier_d2 = d2[k];
  }
}

// Cloned for AVX-512, AVX2 and baseline x86-64 (picked at load time); the same operations in
// the same order in each, so the same sums.
// kMetric and kNormalTest are u.mode.x and u.mode.z, made constants so that each instantiation
// keeps only its metric's arithmetic (the same operations as the general IcpPairTerm).
template <int kMetric, int kNormalTest>
VKSLAM_CPU_CLONES
shader::NormalSums SumBlock(const IcpTerm::Storage& s, const shader::IcpPush& push, int begin,
                            int end) {
  shader::IcpPush u = push;
  u.mode.x = kMetric;
  u.mode.z = kNormalTest;
  const bool normals = kMetric == shader::kIcpPointToPlane || kNormalTest == 1;
  const bool gicp = kMetric == shader::kIcpGicp;
  PairSums sum;
  int i = begin;
  if constexpr (kMetric == shader::kIcpPointToPlane && kNormalTest == 0) {
    shader::IcpPair pairs[8];
    for (; i + 8 <= end; i += 8) {
      PointToPlanePairs8(s, u, i, pairs);
      for (const shader::IcpPair& pair : pairs) sum.Add(pair);
    }
  }
  shader::mat3 c_source(0.0f), c_target(0.0f);  // stay zero unless GICP
  for (; i < end; ++i) {
    const int j = s.pairs[i];
    const bool found = j >= 0;
    const int jj = found ? j : 0;
    const vec3 n_source = u.mode.z == 1 ? Xyz(s.source_normals[i]) : vec3(0.0f);
    const vec3 n_target = normals && found ? Xyz(s.target_normals[jj]) : vec3(0.0f);
    if (gicp && found) {
      c_source = shader::SymmetricFromPacked(V4(s.source_covariances[2 * i]),
                                             V4(s.source_covariances[2 * i + 1]));
      c_target = shader::SymmetricFromPacked(V4(s.target_covariances[2 * jj]),
                                             V4(s.target_covariances[2 * jj + 1]));
    }
    sum.Add(shader::IcpPairTerm(Xyz(s.source_points[i]), n_source, c_source,
                                Xyz(s.target_points[jj]), n_target, c_target, found, u));
  }
  return sum.Sums();
}

}  // namespace

NormalEquations ReduceIcpCpu(const IcpTerm::Storage& s, const shader::IcpPush& push, int threads,
                             double* inlier_d2_sum) {
  const int n = int(s.source_points.size());
  const int blocks = (n + kIcpPointsPerGroup - 1) / kIcpPointsPerGroup;
  std::vector<shader::NormalSums> partial(static_cast<size_t>(blocks));
  using SumBlockFn = shader::NormalSums (*)(const IcpTerm::Storage&, const shader::IcpPush&, int,
                                            int);
  static constexpr SumBlockFn kSumBlocks[3][2] = {{SumBlock<0, 0>, SumBlock<0, 1>},
                                                  {SumBlock<1, 0>, SumBlock<1, 1>},
                                                  {SumBlock<2, 0>, SumBlock<2, 1>}};
  const SumBlockFn sum_block = kSumBlocks[push.mode.x][push.mode.z == 1 ? 1 : 0];
  // Small clouds are not worth waking the thread team.
  const int team = n >= 8 * kIcpPointsPerGroup ? threads : 1;
#pragma omp parallel for schedule(static) num_threads(team)
  for (int b = 0; b < blocks; ++b) {
    const int begin = b * kIcpPointsPerGroup;
    partial[size_t(b)] = sum_block(s, push, begin, std::min(n, begin + kIcpPointsPerGroup));
  }
  std::array<double, 32> total{};
  for (const shader::NormalSums& p : partial) AddNormalSums(p, total.data());
  *inlier_d2_sum = total[30];
  return UnpackNormalSums(total.data());
}

}  // namespace internal

float IcpLossWeight(RobustLoss loss, float k, float e2) {
  shader::IcpPush u{};
  u.mode = shader::ivec4(0, int(loss), 0, 0);
  u.limits = shader::vec4(k, 0.0f, 0.0f, 0.0f);
  return shader::IcpLossWeightCost(e2, u).x;
}

float IcpLossCost(RobustLoss loss, float k, float e2) {
  shader::IcpPush u{};
  u.mode = shader::ivec4(0, int(loss), 0, 0);
  u.limits = shader::vec4(k, 0.0f, 0.0f, 0.0f);
  return shader::IcpLossWeightCost(e2, u).y;
}

}  // namespace vkslam
