// CPU twin of depth_to_metres.comp (float mode) and depth_downsample.comp.
#include <cstring>

#include "vkslam/kernels/core/cpu_clones_internal.h"
#include "vkslam/kernels/image/normals_backends.h"
#include "vkslam/kernels/image/pyramid_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/depth.glsl"
}  // namespace
}  // namespace shader

namespace internal {
namespace {

// Level 0: the input with every unusable depth (NaN, inf) set to 0.
constexpr float kNoMaxDepth = 3.0e38f;

// One coarse row from fine rows `top` and `bottom` (bottom may be null: past the last fine row,
// read as 0, as the shader reads pixels outside the image), for a fine row of fine_w pixels:
// the blocks inside the row without bounds tests, so the loop vectorizes (clones as in
// normals_cpu.cpp), then an odd width's last column.
VKSLAM_CPU_CLONES
void DownsampleRow(const float* top, const float* bottom, int fine_w, int coarse_w,
                   float max_jump_ratio, float* out) {
  const int whole = fine_w / 2;  // blocks with both columns inside the row
  if (bottom != nullptr) {
    for (int u = 0; u < whole; ++u) {
      out[u] = shader::DownsampleDepthBlock(top[2 * u], top[2 * u + 1], bottom[2 * u],
                                            bottom[2 * u + 1], max_jump_ratio);
    }
  } else {
    for (int u = 0; u < whole; ++u) {
      out[u] = shader::DownsampleDepthBlock(top[2 * u], top[2 * u + 1], 0.0f, 0.0f, max_jump_ratio);
    }
  }
  for (int u = whole; u < coarse_w; ++u) {  // an odd width's last column
    out[u] = shader::DownsampleDepthBlock(top[2 * u], 0.0f, bottom != nullptr ? bottom[2 * u] : 0.0f,
                                          0.0f, max_jump_ratio);
  }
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
    DownsampleDepthCpu(fine.data.data(), fine.width, fine.height, options.max_depth_jump_ratio,
                       threads, (*levels)[size_t(l)].data.data());
  }
}

void DownsampleDepthCpu(const float* fine, int fine_w, int fine_h, float max_depth_jump_ratio,
                        int threads, float* coarse) {
  const int coarse_w = CoarserSize(fine_w), coarse_h = CoarserSize(fine_h);
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int v = 0; v < coarse_h; ++v) {
    const float* top = fine + size_t(2 * v) * size_t(fine_w);
    const float* bottom = 2 * v + 1 < fine_h ? top + fine_w : nullptr;
    DownsampleRow(top, bottom, fine_w, coarse_w, max_depth_jump_ratio,
                  coarse + size_t(v) * size_t(coarse_w));
  }
}

}  // namespace internal
}  // namespace vkslam
