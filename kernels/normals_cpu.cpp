// CPU twin of normals_cross.comp / normals_covariance.comp: the same per-pixel functions from
// shaders/common/normals.glsl, looped over rows with OpenMP. Each thread owns a band of rows and
// keeps the 2 r + 1 sanitized depth rows its window needs in a small ring (padded by r zeros on
// both sides, so the inner loop has no bounds tests and vectorizes).
#include <omp.h>

#include <cstdint>
#include <cstring>
#include <vector>

#include "vkslam/kernels/normals_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/normals.glsl"
}  // namespace
}  // namespace shader
namespace {

using shader::NormalResult;
using shader::NormalsPush;
using shader::vec2;
using shader::vec3;

inline uint32_t RawWord(const uint16_t* d, size_t i) { return d[i]; }
inline uint32_t RawWord(const float* d, size_t i) {
  uint32_t bits;
  std::memcpy(&bits, d + i, sizeof(bits));
  return bits;
}

// Sanitized depth rows v - r .. v + r of one thread's band, each padded by r zeros.
template <typename T>
class DepthRowRing {
 public:
  DepthRowRing(const T* raw, const NormalsPush& p, int radius)
      : raw_(raw), width_(p.size_window.x), height_(p.size_window.y),
        is_float_(p.depth_format.z > 0.0f ? 1 : 0), inv_scale_(p.depth_format.y),
        range_(p.inv_focal_range.z, p.inv_focal_range.w), radius_(radius),
        stride_(width_ + 2 * radius),
        slots_(2 * radius + 1), storage_(size_t(stride_) * (slots_ + 1), 0.0f),
        loaded_(slots_, -1) {}

  // Pointer to column 0 of row v (columns -r .. w - 1 + r are readable); a zero row outside.
  const float* Row(int v) {
    if (v < 0 || v >= height_) return storage_.data() + size_t(stride_) * slots_ + radius_;
    const int slot = v % slots_;
    float* row = storage_.data() + size_t(stride_) * slot + radius_;
    if (loaded_[slot] != v) {
      // The unpacked half of RawDepthToMetres in the shaders: same conversion, same bits.
      const size_t base = size_t(v) * size_t(width_);
      for (int u = 0; u < width_; ++u) {
        row[u] = shader::SanitizedDepth(RawWord(raw_, base + u), is_float_, inv_scale_, range_);
      }
      loaded_[slot] = v;
    }
    return row;
  }

 private:
  const T* raw_;
  int width_, height_, is_float_;
  float inv_scale_;
  vec2 range_;
  int radius_, stride_, slots_;
  std::vector<float> storage_;  // slots_ rows + one zero row
  std::vector<int> loaded_;
};

inline void Store(const NormalResult& r, size_t i, float* __restrict points,
                  float* __restrict normals, uint8_t* __restrict valid) {
  points[4 * i + 0] = r.point.x;
  points[4 * i + 1] = r.point.y;
  points[4 * i + 2] = r.point.z;
  points[4 * i + 3] = r.point.w;
  normals[4 * i + 0] = r.normal.x;
  normals[4 * i + 1] = r.normal.y;
  normals[4 * i + 2] = r.normal.z;
  normals[4 * i + 3] = r.normal.w;
  // A valid normal is a unit vector, an invalid one is exactly 0: the mask is exact.
  valid[i] = (r.normal.x != 0.0f) | (r.normal.y != 0.0f) | (r.normal.z != 0.0f);
}

template <NormalMethod kMethod, int kRadius, typename T>
inline void NormalsBand(const T* raw, const NormalsPush& push, int v_begin, int v_end,
                        float* __restrict points, float* __restrict normals,
                        uint8_t* __restrict valid) {
  // A local copy the compiler can keep in registers: the shared functions take the push
  // constants by value, and copying them from memory in every iteration blocks vectorization.
  const NormalsPush p = push;
  const int w = p.size_window.x;
  DepthRowRing<T> ring(raw, p, kRadius);
  for (int v = v_begin; v < v_end; ++v) {
    const float* __restrict rows[2 * kRadius + 1];
    for (int dv = -kRadius; dv <= kRadius; ++dv) rows[dv + kRadius] = ring.Row(v + dv);
    const size_t base = size_t(v) * size_t(w);
    for (int u = 0; u < w; ++u) {
      NormalResult r;
      if constexpr (kMethod == NormalMethod::kCrossProduct) {
        const float* mid = rows[1];
        r = shader::CrossProductNormal(vec2(float(u), float(v)), mid[u], mid[u - 1], mid[u + 1],
                                       rows[0][u], rows[2][u], p);
      } else {
        const float zc = rows[kRadius][u];
        const vec3 centre = shader::Unproject(vec2(float(u), float(v)), zc, p.intrinsics,
                                              vec2(p.inv_focal_range.x, p.inv_focal_range.y));
        shader::WindowMoments m = shader::EmptyMoments();
        // One flat loop over the window (row-major, the shader's order) that GCC unrolls fully,
        // so the loop over u vectorizes.
        constexpr int kSide = 2 * kRadius + 1;
#pragma GCC unroll 49
        for (int k = 0; k < kSide * kSide; ++k) {
          const int dv = k / kSide - kRadius, du = k % kSide - kRadius;
          m = shader::AddWindowPixel(m, centre, zc, vec2(float(u + du), float(v + dv)),
                                     rows[dv + kRadius][u + du], p);
        }
        r = shader::CovarianceNormal(m, centre, zc, p);
      }
      Store(r, base + u, points, normals, valid);
    }
  }
}

// One band, compiled for several instruction sets (AVX-512, AVX2, baseline x86-64) and picked
// at load time by the CPU: the library stays portable and still uses the machine's vector width.
// flatten inlines the shared per-pixel functions into the loop so it vectorizes.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_ADDRESS__)
#define VKSLAM_VECTOR_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default"), flatten))
#else
#define VKSLAM_VECTOR_CLONES __attribute__((flatten))
#endif

#define VKSLAM_BAND(name, method, radius, type)                                               \
  VKSLAM_VECTOR_CLONES void name(const type* raw, const NormalsPush& p, int v_begin,         \
                                 int v_end, float* points, float* normals, uint8_t* valid) {  \
    NormalsBand<method, radius>(raw, p, v_begin, v_end, points, normals, valid);              \
  }
VKSLAM_BAND(CrossBandU16, NormalMethod::kCrossProduct, 1, uint16_t)
VKSLAM_BAND(CrossBandF32, NormalMethod::kCrossProduct, 1, float)
VKSLAM_BAND(Covariance3BandU16, NormalMethod::kCovariance, 1, uint16_t)
VKSLAM_BAND(Covariance3BandF32, NormalMethod::kCovariance, 1, float)
VKSLAM_BAND(Covariance5BandU16, NormalMethod::kCovariance, 2, uint16_t)
VKSLAM_BAND(Covariance5BandF32, NormalMethod::kCovariance, 2, float)
VKSLAM_BAND(Covariance7BandU16, NormalMethod::kCovariance, 3, uint16_t)
VKSLAM_BAND(Covariance7BandF32, NormalMethod::kCovariance, 3, float)
#undef VKSLAM_BAND

template <typename T>
using BandFunction = void (*)(const T*, const NormalsPush&, int, int, float*, float*, uint8_t*);

template <typename T>
void RunBands(BandFunction<T> band, const T* raw, const NormalsPush& p, int threads, NormalMap* out) {
  const int h = p.size_window.y;
  float* points = out->points.data()->data();
  float* normals = out->normals.data()->data();
  uint8_t* valid = out->valid.data();
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num(), n = omp_get_num_threads();
    const int v_begin = int(int64_t(h) * t / n), v_end = int(int64_t(h) * (t + 1) / n);
    band(raw, p, v_begin, v_end, points, normals, valid);
  }
}

BandFunction<uint16_t> PickBand(NormalMethod method, int radius, const uint16_t*) {
  if (method == NormalMethod::kCrossProduct) return CrossBandU16;
  return radius == 1 ? Covariance3BandU16 : radius == 2 ? Covariance5BandU16 : Covariance7BandU16;
}
BandFunction<float> PickBand(NormalMethod method, int radius, const float*) {
  if (method == NormalMethod::kCrossProduct) return CrossBandF32;
  return radius == 1 ? Covariance3BandF32 : radius == 2 ? Covariance5BandF32 : Covariance7BandF32;
}

template <typename T>
void Dispatch(const T* raw, const NormalsPush& p,
              NormalMethod method, int threads, NormalMap* out) {
  RunBands(PickBand(method, p.size_window.z, raw), raw, p, threads, out);
}

}  // namespace

void ComputeNormalsCpu(const RawDepth& depth, const shader::NormalsPush& push,
                       NormalMethod method, int threads, NormalMap* out) {
  if (depth.is_float) {
    Dispatch(static_cast<const float*>(depth.data), push, method, threads, out);
  } else {
    Dispatch(static_cast<const uint16_t*>(depth.data), push, method, threads, out);
  }
}

}  // namespace vkslam
