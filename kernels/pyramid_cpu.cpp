// CPU twin of depth_to_metres.comp (float mode) and depth_downsample.comp.
#include <cstring>

#include "vkslam/kernels/normals_backends.h"
#include "vkslam/kernels/pyramid_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/depth.glsl"
}  // namespace
}  // namespace shader

namespace {

// Level 0: the input with every unusable depth (NaN, inf) set to 0.
constexpr float kNoMaxDepth = 3.0e38f;

float FineAt(const DepthImageF32& fine, int u, int v) {
  return (u < fine.width && v < fine.height) ? fine.data[size_t(v) * fine.width + u] : 0.0f;
}

}  // namespace

void BuildDepthPyramidCpu(const DepthImageF32& depth_m, const PyramidOptions& options,
                          int threads, std::vector<DepthImageF32>* levels) {
  // Every pixel of every level is written below, so existing images are only resized.
  auto shape = [&](size_t l, int w, int h) {
    DepthImageF32& image = (*levels)[l];
    image.width = w;
    image.height = h;
    image.data.resize(size_t(w) * size_t(h));
  };
  levels->resize(size_t(options.levels));
  shape(0, depth_m.width, depth_m.height);
  const shader::vec2 range(0.0f, kNoMaxDepth);
  float* level0 = levels->front().data.data();
  const int64_t n = int64_t(depth_m.data.size());
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int64_t i = 0; i < n; ++i) {
    uint32_t bits;
    std::memcpy(&bits, &depth_m.data[i], sizeof(bits));
    level0[i] = shader::SanitizedDepth(bits, 1, 1.0f, range);
  }
  for (int l = 1; l < options.levels; ++l) {
    const DepthImageF32& fine = (*levels)[size_t(l) - 1];
    shape(size_t(l), CoarserSize(fine.width), CoarserSize(fine.height));
    DepthImageF32& coarse = (*levels)[size_t(l)];
#pragma omp parallel for num_threads(threads) schedule(static)
    for (int v = 0; v < coarse.height; ++v) {
      for (int u = 0; u < coarse.width; ++u) {
        coarse.data[size_t(v) * coarse.width + u] = shader::DownsampleDepthBlock(
            FineAt(fine, 2 * u, 2 * v), FineAt(fine, 2 * u + 1, 2 * v),
            FineAt(fine, 2 * u, 2 * v + 1), FineAt(fine, 2 * u + 1, 2 * v + 1),
            options.max_depth_jump_ratio);
      }
    }
  }
}

}  // namespace vkslam
