// CPU twin of normals_cross.comp / normals_covariance.comp: the same per-pixel functions from
// shaders/common/normals.glsl, looped over rows with OpenMP. Each thread owns a band of rows and
// keeps the 2 r + 1 rows of unprojected points its window needs in a small ring (padded by r
// zeros on both sides, so the inner loop has no bounds tests and vectorizes). The shaders
// unproject each neighbour where they read it; the values are the same.
#include <omp.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "vkslam/kernels/core/cpu_clones_internal.h"
#include "vkslam/kernels/image/normals_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/normals.glsl"
}  // namespace
}  // namespace shader
namespace internal {
namespace {

using shader::NormalResult;
using shader::NormalsCellPush;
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

// Scratch rows of the calling thread, kept across calls (slot 0: point ring, 1: result row), so
// a call allocates nothing but its output; 64-byte aligned. Contents are unspecified.
float* ThreadScratch(int slot, size_t floats) {
  thread_local std::vector<float> scratch[2];
  std::vector<float>& s = scratch[slot];
  if (s.size() < floats + 16) s.resize(floats + 16);
  const uintptr_t at = reinterpret_cast<uintptr_t>(s.data());
  return s.data() + ((64 - at % 64) % 64) / sizeof(float);
}

// The point rows v - r .. v + r of one thread's band, each computed once and kept in a ring of
// 2 r + 1 slots, so every pixel is converted and unprojected once however many windows use it.
template <typename T>
class PointRowRing {
 public:
  PointRowRing(const T* raw, const NormalsPush& p, int radius)
      : raw_(raw), p_(p), radius_(radius), stride_(p.size_window.x + 2 * radius),
        slots_(2 * radius + 1), storage_(ThreadScratch(0, size_t(stride_) * 3 * (slots_ + 1))) {
    std::fill(storage_, storage_ + size_t(stride_) * 3 * (slots_ + 1), 0.0f);
    std::fill(loaded_, loaded_ + slots_, -1);
  }

  // Row v; an all-zero row outside the image.
  PointRow Row(int v) {
    const int width = p_.size_window.x;
    if (v < 0 || v >= p_.size_window.y) return Slot(slots_);
    const int slot = v % slots_;
    if (loaded_[slot] != v) {
      float* x = storage_ + size_t(stride_) * 3 * slot + radius_;
      float* y = x + stride_;
      float* z = y + stride_;
      const int is_float = p_.depth_format.z > 0.0f ? 1 : 0;
      const vec2 range(p_.depth_range.x, p_.depth_range.y);
      const size_t base = size_t(v) * size_t(width);
      for (int u = 0; u < width; ++u) {
        // The unpacked half of RawDepthToMetres in the shaders: same conversion, same bits.
        const float depth = shader::SanitizedDepth(RawWord(raw_, base + u), is_float,
                                                   p_.depth_format.y, range);
        const vec3 point = shader::Unproject(p_.camera, vec2(float(u), float(v)), depth);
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
    const float* x = storage_ + size_t(stride_) * 3 * slot + radius_;
    return {x, x + stride_, x + 2 * stride_};
  }

  const T* raw_;
  NormalsPush p_;
  int radius_, stride_, slots_;
  float* storage_;  // slots_ rows + one zero row, each x | y | z
  int loaded_[7];   // image row held by each slot (slots_ <= 7), -1 = none
};

// One image row of normals as four component arrays (x, y, z, curvature): the pixel loop
// stores each component contiguously, which vectorizes without shuffles.
class ResultRow {
 public:
  explicit ResultRow(int width)
      : stride_((width + 15) / 16 * 16), storage_(ThreadScratch(1, size_t(stride_) * 4)) {}
  float* Component(int k) { return storage_ + size_t(stride_) * k; }

 private:
  int stride_;
  float* storage_;
};

// Writes 16 pixels given as four component vectors as 16 vec4: out[4 i + k] = c_k[i]. Two rounds
// of two-source shuffles (a 4 x 16 transpose in registers), because the compiler turns the
// strided stores of the plain loop into one extract per float.
typedef float Float16 __attribute__((vector_size(64)));
typedef int Int16 __attribute__((vector_size(64)));
inline void Interleave16(Float16 x, Float16 y, Float16 z, Float16 w, float* __restrict out) {
  const Int16 pair_lo = {0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23};
  const Int16 pair_hi = {8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31};
  const Int16 quad_lo = {0, 1, 16, 17, 2, 3, 18, 19, 4, 5, 20, 21, 6, 7, 22, 23};
  const Int16 quad_hi = {8, 9, 24, 25, 10, 11, 26, 27, 12, 13, 28, 29, 14, 15, 30, 31};
  const Float16 xy_lo = __builtin_shuffle(x, y, pair_lo), xy_hi = __builtin_shuffle(x, y, pair_hi);
  const Float16 zw_lo = __builtin_shuffle(z, w, pair_lo), zw_hi = __builtin_shuffle(z, w, pair_hi);
  const Float16 o[4] = {__builtin_shuffle(xy_lo, zw_lo, quad_lo),
                        __builtin_shuffle(xy_lo, zw_lo, quad_hi),
                        __builtin_shuffle(xy_hi, zw_hi, quad_lo),
                        __builtin_shuffle(xy_hi, zw_hi, quad_hi)};
  std::memcpy(out, o, sizeof(o));
}

inline Float16 Load16(const float* p) {
  Float16 v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}

// Four component arrays of n pixels as n vec4.
inline void InterleaveVec4(const float* x, const float* y, const float* z, const float* w, int n,
                           float* __restrict out) {
  int u = 0;
  for (; u + 16 <= n; u += 16) {
    Interleave16(Load16(x + u), Load16(y + u), Load16(z + u), Load16(w + u), out + 4 * size_t(u));
  }
  for (; u < n; ++u) {
    out[4 * size_t(u) + 0] = x[u];
    out[4 * size_t(u) + 1] = y[u];
    out[4 * size_t(u) + 2] = z[u];
    out[4 * size_t(u) + 3] = w[u];
  }
}

// Points of one row as vec4: (x, y, z, 1) where z > 0, else 0 (the shaders' r.point), from the
// ring's unprojected row, so the pixel loop does not copy them through the result row.
inline void StorePointRow(const PointRow& row, int n, float* __restrict out) {
  const Float16 zero = {}, one = zero + 1.0f;
  int u = 0;
  for (; u + 16 <= n; u += 16) {
    const Float16 z = Load16(row.z + u);
    const Int16 measured = z > zero;
    Interleave16(measured ? Load16(row.x + u) : zero, measured ? Load16(row.y + u) : zero, z,
                 measured ? one : zero, out + 4 * size_t(u));
  }
  for (; u < n; ++u) {
    const bool measured = row.z[u] > 0.0f;
    out[4 * size_t(u) + 0] = measured ? row.x[u] : 0.0f;
    out[4 * size_t(u) + 1] = measured ? row.y[u] : 0.0f;
    out[4 * size_t(u) + 2] = row.z[u];
    out[4 * size_t(u) + 3] = measured ? 1.0f : 0.0f;
  }
}

// Copies one finished row of normals into the NormalMap's normals and valid mask.
inline void StoreNormalRow(ResultRow& row, int w, size_t base, float* __restrict normals,
                           uint8_t* __restrict valid) {
  const float* nx = row.Component(0);
  const float* ny = row.Component(1);
  const float* nz = row.Component(2);
  InterleaveVec4(nx, ny, nz, row.Component(3), w, normals + 4 * base);
  // A valid normal is a unit vector, an invalid one is exactly 0: the mask is exact.
  for (int u = 0; u < w; ++u) {
    valid[base + u] = (nx[u] != 0.0f) | (ny[u] != 0.0f) | (nz[u] != 0.0f);
  }
}

// Normals of row v for every pixel, into the four component arrays of a ResultRow (separate
// restrict pointers, so the compiler knows the stores do not touch the point rows).
template <NormalMethod kMethod, int kRadius>
inline void PixelRow(const PointRow* rows, int u_begin, int u_end, const NormalsPush& p,
                     float* __restrict nx, float* __restrict ny, float* __restrict nz,
                     float* __restrict curvature) {
  for (int u = u_begin; u < u_end; ++u) {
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
    nx[u] = r.normal.x;
    ny[u] = r.normal.y;
    nz[u] = r.normal.z;
    curvature[u] = r.normal.w;
  }
}

// The first pixel at or after u that is wanted (wanted[u] != 0), or w if none: eight at a time
// over the unwanted stretches, which are most of a row.
inline int NextWanted(const uint8_t* wanted, int u, int w) {
  for (; u + 8 <= w; u += 8) {
    uint64_t eight;
    std::memcpy(&eight, wanted + u, sizeof(eight));
    if (eight != 0) break;
  }
  while (u < w && !wanted[u]) ++u;
  return u;
}

// Normals of the wanted pixels of row v under a cell mask (wanted[u] != 0), zero elsewhere.
// Each run of wanted pixels is computed as one span of a whole number of kBlock pixels (a
// vector of the widest clone: shorter spans fall to the scalar remainder loop, measured 5x
// slower per pixel), moved left where it would pass the row's end; a run that starts inside the
// previous span continues after it. Then the pixels not wanted are cleared. (Spans need not be
// aligned: a pixel's normal does not depend on the span it is computed in.)
template <NormalMethod kMethod, int kRadius>
inline void MaskedPixelRow(const PointRow* rows, const uint8_t* wanted, int w,
                           const NormalsPush& p, ResultRow& results) {
  constexpr int kBlock = 16;
  float* c[4] = {results.Component(0), results.Component(1), results.Component(2),
                 results.Component(3)};
  int computed_end = 0;  // pixels before it are computed
  for (int u = NextWanted(wanted, 0, w); u < w; u = NextWanted(wanted, u, w)) {
    int run_end = u + 1;
    while (run_end < w && wanted[run_end]) ++run_end;
    const int length = (run_end - u + kBlock - 1) / kBlock * kBlock;
    int begin = u, end = u + length;
    if (end > w) end = w, begin = std::max(computed_end, w - length);
    PixelRow<kMethod, kRadius>(rows, begin, end, p, c[0], c[1], c[2], c[3]);
    computed_end = u = end;
  }
  for (int k = 0; k < 4; ++k) {
    for (int x = 0; x < w; ++x) c[k][x] = wanted[x] ? c[k][x] : 0.0f;
  }
}

// Rows v_begin .. v_end - 1 into the NormalMap arrays, or to `sink` when it is set.
template <NormalMethod kMethod, int kRadius, typename T>
inline void NormalsBand(const T* raw, const NormalsPush& push, const NormalsCellPush& mask,
                        const uint8_t* cells, int v_begin, int v_end, float* __restrict points,
                        float* __restrict normals, uint8_t* __restrict valid,
                        NormalRowSink* sink) {
  // A local copy the compiler can keep in registers: the shared functions take the push
  // constants by value, and copying them from memory in every iteration blocks vectorization.
  const NormalsPush p = push;
  const int w = p.size_window.x;
  PointRowRing<T> ring(raw, p, kRadius);
  ResultRow results(w);
  const bool masked = mask.cells.x != 0;
  const int level = mask.cells.y, cells_w = mask.cells.z, cells_h = mask.cells.w;
  std::vector<uint8_t> wanted(masked ? size_t(w) : 0);
  const uint8_t* wanted_row = nullptr;  // the cell row `wanted` was filled from
  for (int v = v_begin; v < v_end; ++v) {
    PointRow rows[2 * kRadius + 1];
    for (int dv = -kRadius; dv <= kRadius; ++dv) rows[dv + kRadius] = ring.Row(v + dv);
    if (masked) {
      // Rows in the same row of cells (2^level of them) share the wanted pixels.
      const uint8_t* cell_row = cells + size_t(std::min(v >> level, cells_h - 1)) * size_t(cells_w);
      if (cell_row != wanted_row) {
        for (int u = 0; u < w; ++u) wanted[size_t(u)] = cell_row[std::min(u >> level, cells_w - 1)];
        wanted_row = cell_row;
      }
      MaskedPixelRow<kMethod, kRadius>(rows, wanted.data(), w, p, results);
    } else {
      PixelRow<kMethod, kRadius>(rows, 0, w, p, results.Component(0), results.Component(1),
                                 results.Component(2), results.Component(3));
    }
    if (sink != nullptr) {
      const PointRow& centre = rows[kRadius];
      sink->Row(v, {centre.x, centre.y, centre.z, results.Component(0), results.Component(1),
                    results.Component(2), results.Component(3)});
      continue;
    }
    const size_t base = size_t(v) * size_t(w);
    StorePointRow(rows[kRadius], w, points + 4 * base);
    StoreNormalRow(results, w, base, normals, valid);
  }
}

// One band, compiled for several instruction sets and picked at load time by the CPU
// (kernels/core/cpu_clones_internal.h): the library stays portable and still uses the machine's vector width.
// flatten inlines the shared per-pixel functions into the loop so it vectorizes.
#define VKSLAM_BAND(name, method, radius, type)                                             \
  VKSLAM_CPU_CLONES void name(const type* raw, const NormalsPush& p,                        \
                              const NormalsCellPush& mask, const uint8_t* cells,             \
                              int v_begin, int v_end, float* points, float* normals,         \
                              uint8_t* valid, NormalRowSink* sink) {                         \
    NormalsBand<method, radius>(raw, p, mask, cells, v_begin, v_end, points, normals, valid, \
                                sink);                                                       \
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
using BandFunction = void (*)(const T*, const NormalsPush&, const NormalsCellPush&,
                              const uint8_t*, int, int, float*, float*, uint8_t*,
                              NormalRowSink*);

template <typename T>
void RunBands(BandFunction<T> band, const T* raw, const NormalsPush& p,
              const NormalsCellPush& mask, const uint8_t* cells, int threads, NormalMap* out) {
  const int h = p.size_window.y;
  float* points = out->points.data()->data();
  float* normals = out->normals.data()->data();
  uint8_t* valid = out->valid.data();
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num(), n = omp_get_num_threads();
    const int v_begin = int(int64_t(h) * t / n), v_end = int(int64_t(h) * (t + 1) / n);
    band(raw, p, mask, cells, v_begin, v_end, points, normals, valid, nullptr);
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
void Dispatch(const T* raw, const NormalsPush& p, const NormalsCellPush& mask,
              const uint8_t* cells, NormalMethod method, int threads, NormalMap* out) {
  RunBands(PickBand(method, p.size_window.z, raw), raw, p, mask, cells, threads, out);
}

}  // namespace

void ComputeNormalRowsCpu(const RawDepth& depth, const shader::NormalsPush& push,
                          const shader::NormalsCellPush& mask, const uint8_t* cells,
                          NormalMethod method, int v_begin, int v_end, NormalRowSink* sink) {
  if (depth.is_float) {
    const float* raw = static_cast<const float*>(depth.data);
    PickBand(method, push.size_window.z, raw)(raw, push, mask, cells, v_begin, v_end, nullptr,
                                              nullptr, nullptr, sink);
  } else {
    const uint16_t* raw = static_cast<const uint16_t*>(depth.data);
    PickBand(method, push.size_window.z, raw)(raw, push, mask, cells, v_begin, v_end, nullptr,
                                              nullptr, nullptr, sink);
  }
}

void ComputeNormalsCpu(const RawDepth& depth, const shader::NormalsPush& push,
                       const shader::NormalsCellPush& mask, const uint8_t* cells,
                       NormalMethod method, int threads, NormalMap* out) {
  if (depth.is_float) {
    Dispatch(static_cast<const float*>(depth.data), push, mask, cells, method, threads, out);
  } else {
    Dispatch(static_cast<const uint16_t*>(depth.data), push, mask, cells, method, threads, out);
  }
}

}  // namespace internal
}  // namespace vkslam
