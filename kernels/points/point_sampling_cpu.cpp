// CPU twins of the sampling_*.comp shaders: the same per-point functions from
// shaders/common/point_sampling.glsl over the points (keep masks one 32-point word at a time,
// as the shaders do), with OpenMP.
#include <cmath>
#include <cstdint>
#include <vector>

#include "vkslam/kernels/points/point_kernels_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/point_sampling.glsl"
}  // namespace
}  // namespace shader
namespace internal {
namespace {

// words[w] = the keep bits of points 32 w .. 32 w + 31 (keep(i) for i < n).
template <typename Keep>
void FillMask(size_t n, int threads, Keep keep, uint32_t* words) {
  const int64_t word_count = int64_t(KeepWords(n));
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int64_t w = 0; w < word_count; ++w) {
    uint32_t bits = 0;
    for (int b = 0; b < 32; ++b) {
      const int64_t i = 32 * w + b;
      if (i < int64_t(n) && keep(int(i))) bits |= 1u << b;
    }
    words[w] = bits;
  }
}

shader::vec3 Vec3(const Eigen::Vector3f& v) { return shader::vec3(v.x(), v.y(), v.z()); }

}  // namespace

void RandomKeepCpu(size_t n, uint32_t seed, uint32_t limit, int threads, uint32_t* words) {
  FillMask(
      n, threads, [seed, limit](int i) { return shader::PointHash(seed, uint32_t(i)) <= limit; },
      words);
}

void CurvatureKeepCpu(const float* curvature, size_t n, float threshold, int threads,
                      uint32_t* words) {
  FillMask(
      n, threads, [curvature, threshold](int i) { return curvature[i] >= threshold; }, words);
}

void NormalSpaceCpu(const Eigen::Vector3f* normals, size_t n, const NormalSpaceRule& rule,
                    size_t target, int threads, uint32_t* words) {
  const int side = rule.side;
  std::vector<int> cells(n);
  const int64_t count = int64_t(n);
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int64_t i = 0; i < count; ++i)
    cells[size_t(i)] = shader::NormalCubeCell(Vec3(normals[i]), side);
  std::vector<uint32_t> counts(size_t(6 * side * side), 0u);
  for (int cell : cells) {
    if (cell >= 0) ++counts[size_t(cell)];
  }
  const std::vector<uint32_t> cell_rule = NormalSpaceCellRule(counts, target);
  const uint32_t seed = rule.seed;
  FillMask(
      n, threads,
      [&cells, &cell_rule, seed](int i) {
        const int cell = cells[size_t(i)];
        return cell >= 0 && cell_rule[2 * size_t(cell)] != 0u &&
               shader::PointHash(seed, uint32_t(i)) <= cell_rule[2 * size_t(cell) + 1];
      },
      words);
}

void LoamSmoothnessCpu(const Eigen::Vector3f* points, size_t n, int width, int half_window,
                       int threads, float* smoothness) {
  const int m = half_window;
  const int64_t count = int64_t(n);
  // The shader's points buffer: missing points (NaN) become (0, 0, 0) with a "missing" flag.
  auto measured = [points](int64_t i) { return points[i].allFinite(); };
  auto point = [points, &measured](int64_t i) {
    return measured(i) ? Vec3(points[i]) : shader::vec3(0.0f);
  };
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int64_t i = 0; i < count; ++i) {
    const int column = int(i % width);
    bool complete = column >= m && column + m < width && measured(i);
    const shader::vec3 centre = point(i);
    shader::vec3 sum(0.0f);
    for (int j = -m; j <= m; ++j) {
      if (j == 0) continue;
      const int64_t neighbour = complete ? i + j : i;
      complete = complete && measured(neighbour);
      sum += point(neighbour) - centre;
    }
    smoothness[i] = shader::LoamSmoothness(sum, centre, m, complete);
  }
}

}  // namespace internal
}  // namespace vkslam
