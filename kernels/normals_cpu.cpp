// CPU twin of normals_cross.comp / normals_covariance.comp: the same per-pixel functions from
// shaders/common/normals.glsl, looped over rows with OpenMP. Each thread owns a band of rows and
// keeps the 2 r + 1 rows of unprojected points its window needs in a small ring (padded by r
// zeros on both sides, so the inner loop has no bounds tests and vectorizes). The shaders
// unproject each neighbour where they read it; the values are the same.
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

// One image row of unprojected points (Unproject of the sanitized depth, z = 0 where
// unusable), as three arrays so the pixel loop loads them as vectors; columns -r .. w - 1 + r
// are readable (zeros outside the image).
struct PointRow {
  const float* x;
  const float* y;
  const float* z;
};

inline vec3 PointAt(const PointRow& row, int u) { return vec3(row.x[u], row.y[u], row.z[u]); }

// The point rows v - r .. v + r of one thread's band, each computed once and kept in a ring of
// 2 r + 1 slots, so every pixel is converted and unprojected once however many windows use it.
template <typename T>
class PointRowRing {
 public:
  PointRowRing(const T* raw, const NormalsPush& p, int radius)
      : raw_(raw), p_(p), radius_(radius), stride_(p.size_window.x + 2 * radius),
        slots_(2 * radius + 1), storage_(size_t(stride_) * 3 * (slots_ + 1), 0.0f),
        loaded_(slots_, -1) {}

  // Row v; an all-zero row outside the image.
  PointRow Row(int v) {
    const int width = p_.size_window.x;
    if (v < 0 || v >= p_.size_window.y) return Slot(slots_);
    const int slot = v % slots_;
    if (loaded_[slot] != v) {
      float* x = storage_.data() + size_t(stride_) * 3 * slot + radius_;
      float* y = x + stride_;
      float* z = y + stride_;
      const int is_float = p_.depth_format.z > 0.0f ? 1 : 0;
      const vec2 range(p_.inv_focal_range.z, p_.inv_focal_range.w);
      const vec2 inv_focal(p_.inv_focal_range.x, p_.inv_focal_range.y);
      const size_t base = size_t(v) * size_t(width);
      for (int u = 0; u < width; ++u) {
        // The unpacked half of RawDepthToMetres in the shaders: same conversion, same bits.
        const float depth = shader::SanitizedDepth(RawWord(raw_, base + u), is_float,
                                                   p_.depth_format.y, range);
        const vec3 point = shader::Unproject(vec2(float(u), float(v)), depth, p_.intrinsics,
                                             inv_focal);
        x[u] = point.x;
        y[u] = point.y;
        z[u] = point.z;
      }
      loaded_[slot] = v;
    }
    return Slot(slot);
  }

 private:
  PointRow Slot(int slot) const {
    const float* x = storage_.data() + size_t(stride_) * 3 * slot + radius_;
    return {x, x + stride_, x + 2 * stride_};
  }

  const T* raw_;
  NormalsPush p_;
  int radius_, stride_, slots_;
  std::vector<float> storage_;  // slots_ rows + one zero row, each x | y | z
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
  PointRowRing<T> ring(raw, p, kRadius);
  for (int v = v_begin; v < v_end; ++v) {
    PointRow rows[2 * kRadius + 1];
    for (int dv = -kRadius; dv <= kRadius; ++dv) rows[dv + kRadius] = ring.Row(v + dv);
    const size_t base = size_t(v) * size_t(w);
    for (int u = 0; u < w; ++u) {
      NormalResult r;
      const vec3 centre = PointAt(rows[kRadius], u);
      if constexpr (kMethod == NormalMethod::kCrossProduct) {
        r = shader::CrossProductNormal(centre, PointAt(rows[1], u - 1), PointAt(rows[1], u + 1),
                                       PointAt(rows[0], u), PointAt(rows[2], u), p);
      } else {
        shader::WindowMoments m = shader::EmptyMoments();
        // One flat loop over the window (row-major, the shader's order) that GCC unrolls fully,
        // so the loop over u vectorizes.
        constexpr int kSide = 2 * kRadius + 1;
#pragma GCC unroll 49
        for (int k = 0; k < kSide * kSide; ++k) {
          const int dv = k / kSide - kRadius, du = k % kSide - kRadius;
          m = shader::AddWindowPoint(m, centre, PointAt(rows[dv + kRadius], u + du), p);
        }
        r = shader::CovarianceNormal(m, centre, centre.z, p);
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
