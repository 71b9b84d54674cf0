// CPU twin of the dense alignment shaders (rgbd_photometric, rgbd_geometric,
// robust_scale_*, normal_equations_*): the same per-pixel functions; rows split among OpenMP
// threads; sums per row in float as a shader group does, then in double.
#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "vkslam/kernels/core/cpu_clones_internal.h"
#include "vkslam/kernels/rgbd/rgbd_alignment_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/rgbd.glsl"
}  // namespace
}  // namespace shader

namespace internal {
namespace {

using shader::ResidualRow;
using shader::vec2;
using shader::vec3;
using shader::vec4;

vec4 ToVec4(const Eigen::Vector4f& v) { return vec4(v.x(), v.y(), v.z(), v.w()); }

// rgbd_photometric.comp's RowAt.
ResidualRow PhotometricRowAt(const RgbdLevelHost& ref, const RgbdLevelHost& cur, int i,
                             const shader::WarpPush& p) {
  const vec4 point = ToVec4(ref.normals.points[i]);
  if (point.w == 0.0f) return shader::NoResidual(shader::kRowNoCandidate);
  const vec3 q = shader::TransformPoint(p.T_current_reference, vec3(point));
  if (q.z <= 0.0f) return shader::NoResidual(shader::kRowRejected);
  const vec2 uv = shader::Project(p.current_camera, q);
  const int w = p.sizes.z;
  if (!(uv.x >= 0.0f && uv.y >= 0.0f && uv.x < float(w - 1) && uv.y < float(p.sizes.w - 1))) {
    return shader::NoResidual(shader::kRowRejected);
  }
  const int cx = int(std::floor(uv.x)), cy = int(std::floor(uv.y));
  const vec2 t = uv - vec2(float(cx), float(cy));
  const int j = cy * w + cx;
  const float* I = cur.intensity.data();
  const float intensity = shader::Bilinear(I[j], I[j + 1], I[j + w], I[j + w + 1], t);
  const Eigen::Vector2f* G = cur.gradient.data();
  const vec2 gradient(
      shader::Bilinear(G[j].x(), G[j + 1].x(), G[j + w].x(), G[j + w + 1].x(), t),
      shader::Bilinear(G[j].y(), G[j + 1].y(), G[j + w].y(), G[j + w + 1].y(), t));
  return shader::PhotometricRow(q, intensity, gradient, ref.intensity[i], p.current_camera);
}

// rgbd_geometric.comp's RowAt.
ResidualRow GeometricRowAt(const RgbdLevelHost& ref, const RgbdLevelHost& cur, int i,
                           const shader::WarpPush& p) {
  const vec4 point = ToVec4(ref.normals.points[i]);
  const vec3 n_ref = vec3(ToVec4(ref.normals.normals[i]));
  if (point.w == 0.0f || shader::dot(n_ref, n_ref) == 0.0f)
    return shader::NoResidual(shader::kRowNoCandidate);
  const vec3 q = shader::TransformPoint(p.T_current_reference, vec3(point));
  if (q.z <= 0.0f) return shader::NoResidual(shader::kRowRejected);
  const vec2 uv = shader::Project(p.current_camera, q) + vec2(0.5f);
  if (!(uv.x >= 0.0f && uv.y >= 0.0f && uv.x < float(p.sizes.z) && uv.y < float(p.sizes.w))) {
    return shader::NoResidual(shader::kRowRejected);
  }
  const int j = int(uv.y) * p.sizes.z + int(uv.x);
  const vec4 s = ToVec4(cur.normals.points[j]);
  const vec3 n = vec3(ToVec4(cur.normals.normals[j]));
  const vec3 d = q - vec3(s);
  const bool matched =
      s.w != 0.0f && shader::dot(n, n) != 0.0f && shader::dot(d, d) <= p.limits.x * p.limits.x &&
      shader::dot(shader::RotateVector(p.T_current_reference, n_ref), n) >= p.limits.y;
  return matched ? shader::PointToPlaneRow(q, vec3(s), n)
                 : shader::NoResidual(shader::kRowRejected);
}

// Residual rows kept per image row, compacted: row v's accepted residuals (flag 2) occupy
// [v * width, v * width + count[v]) of seven float arrays (the Jacobian's six entries and r), so
// the scale and reduction passes read contiguous floats and vectorise.
struct CompactRows {
  float* j[6];
  float* r;
};

CompactRows Columns(AlignmentWorkspace* ws, size_t n) {
  ws->columns.resize(7 * n);
  CompactRows c;
  for (int k = 0; k < 6; ++k) c.j[k] = ws->columns.data() + size_t(k) * n;
  c.r = ws->columns.data() + 6 * n;
  return c;
}

VKSLAM_CPU_CLONES
void ResidualPass(const RgbdLevelHost& ref, const RgbdLevelHost& cur, int width, int rows,
                  const PreparedTerm& term, bool photometric, int threads, const CompactRows& c,
                  AlignmentWorkspace* ws) {
  ws->row_count.resize(size_t(rows));
  ws->row_candidates.resize(size_t(rows));
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int v = 0; v < rows; ++v) {
    const size_t base = size_t(v) * size_t(width);
    int count = 0, candidates = 0;
    for (int u = 0; u < width; ++u) {
      const int i = int(base) + u;
      const ResidualRow row = photometric ? PhotometricRowAt(ref, cur, i, term.warp)
                                          : GeometricRowAt(ref, cur, i, term.warp);
      const float flag = row.rotation_flag.w;
      candidates += flag > shader::kRowNoCandidate ? 1 : 0;
      if (flag != shader::kRowResidual) continue;
      const size_t k = base + size_t(count++);
      c.j[0][k] = row.translation_r.x;
      c.j[1][k] = row.translation_r.y;
      c.j[2][k] = row.translation_r.z;
      c.j[3][k] = row.rotation_flag.x;
      c.j[4][k] = row.rotation_flag.y;
      c.j[5][k] = row.rotation_flag.z;
      c.r[k] = row.translation_r.w;
    }
    ws->row_count[size_t(v)] = count;
    ws->row_candidates[size_t(v)] = candidates;
  }
}

constexpr int kLanes = 8;  // float lanes per accumulator: the loops below vectorise across them

// sum over rows of per-row sums of term(r) (float lanes within a row, double across rows, rows
// added in thread order: the same bits every run for a given thread count).
template <typename Term>
double SumOverResiduals(const CompactRows& c, const AlignmentWorkspace& ws, int width, int threads,
                        const Term& term) {
  const int rows = int(ws.row_count.size());
  std::vector<double> partial(size_t(threads), 0.0);
#pragma omp parallel num_threads(threads)
  {
    double local = 0.0;
#pragma omp for schedule(static) nowait
    for (int v = 0; v < rows; ++v) {
      const float* r = c.r + size_t(v) * size_t(width);
      const int count = ws.row_count[size_t(v)];
      float lanes[kLanes] = {};
      int i = 0;
      for (; i + kLanes <= count; i += kLanes) {
        for (int l = 0; l < kLanes; ++l) lanes[l] += term(r[i + l]);
      }
      for (; i < count; ++i) lanes[0] += term(r[i]);
      for (int l = 0; l < kLanes; ++l) local += double(lanes[l]);
    }
    partial[size_t(omp_get_thread_num())] = local;
  }
  double total = 0.0;
  for (double p : partial) total += p;
  return total;
}

// Student-t scale by the same fixed point as robust_scale_*.comp.
float EstimateScale(const CompactRows& c, const AlignmentWorkspace& ws, int width, int64_t count,
                    const shader::ReducePush& p, int iterations, int threads) {
  if (count == 0) return p.weighting.w;
  const float nu = p.weighting.y;
  auto finish = [&](double sum) { return std::max(float(sum / double(count)), p.scale.x); };
  float sigma2 = finish(SumOverResiduals(c, ws, width, threads, [](float r) { return r * r; }));
  for (int k = 0; k < iterations; ++k) {
    const float s2 = sigma2;
    sigma2 = finish(SumOverResiduals(c, ws, width, threads, [s2, nu](float r) {
      return shader::StudentTScaleTerm(r, s2, nu);
    }));
  }
  return sigma2;
}

// Upper-triangular index pairs of H in NormalSums order.
constexpr int kPairA[21] = {0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 4, 4, 5};
constexpr int kPairB[21] = {0, 1, 2, 3, 4, 5, 1, 2, 3, 4, 5, 2, 3, 4, 5, 3, 4, 5, 4, 5, 5};

// Adds one image row's residuals to sums[0..27] (H, g, cost): float lanes, then double.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__)
__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#endif
void AccumulateRow(const CompactRows& c, size_t base, int count, float sigma2,
                   const shader::ReducePush& p, double* sums) {
  float acc[28][kLanes] = {};
  for (int i = 0; i < count; i += kLanes) {
    const int lanes = std::min(kLanes, count - i);
    float j[6][kLanes], r[kLanes], w[kLanes], cost[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      const size_t k = base + size_t(i + (l < lanes ? l : 0));
      const float used = l < lanes ? 1.0f : 0.0f;
      for (int e = 0; e < 6; ++e) j[e][l] = c.j[e][k];
      r[l] = c.r[k];
      w[l] = used * shader::RobustWeight(r[l], sigma2, p);
      cost[l] = used * shader::RobustCost(r[l], sigma2, p);
    }
    for (int q = 0; q < 21; ++q) {
      for (int l = 0; l < kLanes; ++l) acc[q][l] += w[l] * j[kPairA[q]][l] * j[kPairB[q]][l];
    }
    for (int e = 0; e < 6; ++e) {
      for (int l = 0; l < kLanes; ++l) acc[21 + e][l] += w[l] * j[e][l] * r[l];
    }
    for (int l = 0; l < kLanes; ++l) acc[27][l] += cost[l];
  }
  for (int q = 0; q < 28; ++q) {
    for (int l = 0; l < kLanes; ++l) sums[q] += double(acc[q][l]);
  }
}

void EvaluateTerm(const RgbdLevelHost& ref, const RgbdLevelHost& cur, size_t n, int width,
                  const PreparedTerm& term, bool photometric, int threads, AlignmentWorkspace* ws,
                  TermResult* result) {
  const int rows = int(n / size_t(width));
  const CompactRows c = Columns(ws, n);
  ResidualPass(ref, cur, width, rows, term, photometric, threads, c, ws);
  int64_t count = 0, candidates = 0;
  for (int v = 0; v < rows; ++v) {
    count += ws->row_count[size_t(v)];
    candidates += ws->row_candidates[size_t(v)];
  }
  const float sigma2 = term.estimate_scale ? EstimateScale(c, *ws, width, count, term.reduce,
                                                           term.scale_iterations, threads)
                                           : term.reduce.weighting.w;
  // Per-thread sums added in thread order: with the static schedule the same bits every run.
  std::vector<std::array<double, 32>> partial(size_t(threads), std::array<double, 32>{});
#pragma omp parallel num_threads(threads)
  {
    std::array<double, 32>& local = partial[size_t(omp_get_thread_num())];
#pragma omp for schedule(static) nowait
    for (int v = 0; v < rows; ++v) {
      AccumulateRow(c, size_t(v) * size_t(width), ws->row_count[size_t(v)], sigma2, term.reduce,
                    local.data());
    }
  }
  std::array<double, 32> total{};
  for (const std::array<double, 32>& local : partial) {
    for (size_t k = 0; k < 28; ++k) total[k] += local[k];
  }
  total[28] = double(count);
  total[29] = double(candidates);
  result->equations = UnpackNormalSums(total.data());
  result->sigma2 = sigma2;
}

}  // namespace

void EvaluateAlignmentCpu(const RgbdFrameStorage& reference, const RgbdFrameStorage& current,
                          int level, const PreparedAlignment& prepared, int threads,
                          AlignmentWorkspace* workspace, TermResult* photometric,
                          TermResult* geometric) {
  const RgbdLevelHost& ref = reference.host[level];
  const RgbdLevelHost& cur = current.host[level];
  const size_t n = reference.pixels(level);
  const int width = reference.widths[level];
  // Coarse levels (160x120 and 80x60) run on the calling thread: waking the team costs more
  // than their work.
  constexpr size_t kPixelsPerExtraThread = 20000;
  threads = std::max(1, std::min(threads, int(n / kPixelsPerExtraThread)));
  if (prepared.photometric.enabled) {
    EvaluateTerm(ref, cur, n, width, prepared.photometric, true, threads, workspace, photometric);
  }
  if (prepared.geometric.enabled) {
    EvaluateTerm(ref, cur, n, width, prepared.geometric, false, threads, workspace, geometric);
  }
}

}  // namespace internal
}  // namespace vkslam
