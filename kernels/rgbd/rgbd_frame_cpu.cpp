// CPU twin of the RgbdFrame shaders (rgbd_luma, depth_to_metres, rgbd_bilateral,
// depth_downsample, rgbd_intensity_downsample, rgbd_gradient, normals_cross): the same
// per-pixel functions, rows split among OpenMP threads.
#include <algorithm>
#include <cstring>

#include "vkslam/kernels/image/pyramid_backends.h"
#include "vkslam/kernels/rgbd/rgbd_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/depth.glsl"
#include "vkslam/shaders/common/rgbd.glsl"
}  // namespace
}  // namespace shader

namespace internal {
namespace {

void Luma(const RgbImage& rgb, int threads, float* out) {
  const int64_t n = int64_t(rgb.data.size());
  const Rgb8* in = rgb.data.data();
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int64_t i = 0; i < n; ++i) out[i] = shader::Luma(in[i].r, in[i].g, in[i].b);
}

void Metres(const DepthImageU16& depth, const RgbdFrameOptions& o, int threads, float* out) {
  const int64_t n = int64_t(depth.data.size());
  const uint16_t* in = depth.data.data();
  const float inv_scale = 1.0f / o.depth_scale;
  const shader::vec2 range(o.min_depth_m, o.max_depth_m);
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int64_t i = 0; i < n; ++i) out[i] = shader::SanitizedDepth(in[i], 0, inv_scale, range);
}

void Bilateral(const float* in, const shader::BilateralPush& p, int threads, float* out) {
  const int w = p.size_radius.x, h = p.size_radius.y, r = p.size_radius.z;
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const float z_c = in[size_t(v) * w + u];
      float sum = 0.0f, weights = 0.0f;
      for (int dv = -r; dv <= r; ++dv) {
        for (int du = -r; du <= r; ++du) {
          const int uu = u + du, vv = v + dv;
          const bool inside = uu >= 0 && vv >= 0 && uu < w && vv < h;
          const float z_n = inside ? in[size_t(vv) * w + uu] : 0.0f;
          const float weight = shader::BilateralWeight(z_c, z_n, float(du * du + dv * dv), p);
          sum += weight * z_n;
          weights += weight;
        }
      }
      out[size_t(v) * w + u] = z_c > 0.0f ? sum / weights : 0.0f;
    }
  }
}

void DownsampleIntensity(const float* fine, int fw, int fh, int cw, int ch, int threads,
                         float* coarse) {
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int v = 0; v < ch; ++v) {
    const int y = 2 * v;
    const bool below = y + 1 < fh;
    const float* top = fine + size_t(y) * fw;
    const float* bottom = top + fw;
    for (int u = 0; u < cw; ++u) {
      const int x = 2 * u;
      const bool right = x + 1 < fw;
      const float a = top[x];
      const float b = right ? top[x + 1] : 0.0f;
      const float c = below ? bottom[x] : 0.0f;
      const float d = right && below ? bottom[x + 1] : 0.0f;
      const float count = (right ? 2.0f : 1.0f) * (below ? 2.0f : 1.0f);
      coarse[size_t(v) * cw + u] = shader::BlockMean(a, b, c, d, count);
    }
  }
}

void Gradient(const float* in, int w, int h, int threads, Eigen::Vector2f* out) {
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int v = 0; v < h; ++v) {
    const int up = std::max(v - 1, 0), down = std::min(v + 1, h - 1);
    const float* row = in + size_t(v) * w;
    const float* row_up = in + size_t(up) * w;
    const float* row_down = in + size_t(down) * w;
    const float span_v = float(down - up);
    for (int u = 0; u < w; ++u) {
      const int left = std::max(u - 1, 0), right = std::min(u + 1, w - 1);
      out[size_t(v) * w + u] =
          Eigen::Vector2f(shader::Derivative(row[left], row[right], float(right - left)),
                          shader::Derivative(row_up[u], row_down[u], span_v));
    }
  }
}

}  // namespace

void BuildRgbdFrameCpu(const RgbImage& rgb, const DepthImageU16& depth, int threads,
                       RgbdFrameStorage* frame) {
  const int levels = int(frame->widths.size());
  frame->host.resize(size_t(levels));
  for (int l = 0; l < levels; ++l) {
    RgbdLevelHost& level = frame->host[l];
    const size_t n = frame->pixels(l);
    level.depth.resize(n);
    level.intensity.resize(n);
    level.gradient.resize(n);
    level.normals.width = frame->widths[l];
    level.normals.height = frame->heights[l];
    level.normals.points.resize(n);
    level.normals.normals.resize(n);
    level.normals.valid.resize(n);
  }
  RgbdLevelHost& top = frame->host[0];
  Luma(rgb, threads, top.intensity.data());
  Metres(depth, frame->options, threads, top.depth.data());
  if (frame->options.bilateral.enabled) {
    std::vector<float>& raw = frame->unfiltered_depth;
    raw.swap(top.depth);
    top.depth.resize(raw.size());
    Bilateral(raw.data(), FrameBilateralPush(*frame), threads, top.depth.data());
  }
  for (int l = 0; l < levels; ++l) {
    RgbdLevelHost& level = frame->host[l];
    const int w = frame->widths[l], h = frame->heights[l];
    if (l > 0) {
      const RgbdLevelHost& fine = frame->host[l - 1];
      const int fw = frame->widths[l - 1], fh = frame->heights[l - 1];
      DownsampleIntensity(fine.intensity.data(), fw, fh, w, h, threads, level.intensity.data());
      internal::DownsampleDepthCpu(fine.depth.data(), fw, fh, frame->options.max_depth_jump_ratio,
                                   threads, level.depth.data());
    }
    Gradient(level.intensity.data(), w, h, threads, level.gradient.data());
    const internal::RawDepth raw{level.depth.data(), true, w, h};
    internal::ComputeNormalsCpu(raw, FrameNormalsPush(*frame, l), shader::NormalsCellPush{},
                                nullptr, NormalMethod::kCrossProduct, threads, &level.normals);
  }
}

}  // namespace internal
}  // namespace vkslam
