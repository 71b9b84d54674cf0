// CPU twin of the plane-extraction shaders (planes_*.comp): the per-pixel functions of
// shaders/common/planes.glsl, looped over rows with OpenMP. Histograms are summed from
// per-thread copies in thread order, so counts are exact and repeatable.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "vkslam/kernels/core/cpu_clones_internal.h"
#include "vkslam/kernels/image/planes_backends.h"

namespace vkslam {
namespace shader {
namespace {  // each twin gets its own copy, as each shader does
#include "vkslam/shaders/common/planes.glsl"
}  // namespace
}  // namespace shader
namespace internal {
namespace {

using shader::vec3;
using shader::vec4;

inline vec3 Xyz(const Eigen::Vector4f& v) { return vec3(v.x(), v.y(), v.z()); }
inline vec3 Xyz(const vec4& v) { return vec3(v.x, v.y, v.z); }

// Grow-only per-thread scratch: after the first frame a call allocates (and page-faults)
// nothing of image size. Contents are undefined; callers fill what they use.
template <typename T, int kSlot>
std::vector<T>& Scratch(size_t n) {
  thread_local std::vector<T> v;
  if (v.size() < n) v.resize(n);
  return v;
}

template <typename T>
void Reshape(Image<T>* image, int w, int h, T fill) {
  image->width = w;
  image->height = h;
  image->data.assign(size_t(w) * size_t(h), fill);
}

// The candidate-choice rule of the reassignment shaders: the best score wins, equal scores go
// to the lower label, so the order candidates come in does not matter.
inline void KeepBest(float score, int label, float* best, int* best_label) {
  if (score > *best || (score == *best && score >= 0.0f && label < *best_label)) {
    *best = score;
    *best_label = label;
  }
}

// KeepBest over the candidates' PlaneScore for one pixel of the reassignment, dividing (in
// DistanceScore) only where two or more candidates accept it: those that do not never win, and
// a single one that does wins whatever its score. Candidates may come in any order.
class ReassignChoice {
 public:
  ReassignChoice(vec3 normal, float has_normal, vec3 point, float tolerance, float cos_max)
      : normal_(normal),
        point_(point),
        has_normal_(has_normal),
        tolerance_(tolerance),
        cos_max_(cos_max) {}
  void Offer(int label, const vec4& plane) {
    if (!shader::PlaneAccepts(normal_, has_normal_, point_, plane, tolerance_, cos_max_)) return;
    if (++accepted_ == 1) {
      first_label_ = label, first_plane_ = plane;
      return;
    }
    if (accepted_ == 2) Score(first_label_, first_plane_);
    Score(label, plane);
  }
  // The label chosen, 0 for none.
  int Label() const { return accepted_ == 1 ? first_label_ : best_ >= 0.0f ? best_label_ : 0; }

 private:
  void Score(int label, const vec4& plane) {
    KeepBest(shader::PlaneScore(normal_, has_normal_, point_, plane, tolerance_, cos_max_), label,
             &best_, &best_label_);
  }
  vec3 normal_, point_;
  float has_normal_, tolerance_, cos_max_;
  int accepted_ = 0, first_label_ = 0, best_label_ = 0;
  vec4 first_plane_{};
  float best_ = -1.0f;
};

// Sums per-thread histograms (each `size` counts, thread-major) into out.
void SumHistograms(const std::vector<uint32_t>& per_thread, size_t size, int threads,
                   std::vector<uint32_t>* out) {
  out->assign(size, 0u);
  for (int t = 0; t < threads; ++t) {
    const uint32_t* h = per_thread.data() + size_t(t) * size;
    for (size_t i = 0; i < size; ++i) (*out)[i] += h[i];
  }
}

}  // namespace

namespace {

// NeighbourLabelSets on raw rows (restrict: the compiler may vectorize the loops along the row).
// columns: w + 2 radius words of scratch.
VKSLAM_CPU_CLONES void NeighbourLabelRow(const uint16_t* __restrict labels, int w, int h, int v,
                                         int radius, uint64_t* __restrict columns,
                                         uint64_t* __restrict sets) {
  const int y0 = std::max(0, v - radius), y1 = std::min(h - 1, v + radius);
  // Each column's labels over the window's rows (zero columns at both ends), then each window's,
  // the OR of its columns'.
  columns += radius;
  for (int x = -radius; x < w + radius; ++x) columns[x] = 0;
  for (int y = y0; y <= y1; ++y) {
    const uint16_t* row = labels + size_t(y) * size_t(w);
    for (int x = 0; x < w; ++x) columns[x] |= uint64_t(1) << (row[x] & 63);
  }
  for (int u = 0; u < w; ++u) sets[u] = ~uint64_t(1) & columns[u - radius];  // 0 is no plane
  for (int dx = 1 - radius; dx <= radius; ++dx) {
    for (int u = 0; u < w; ++u) sets[u] |= ~uint64_t(1) & columns[u + dx];
  }
}

}  // namespace

void NeighbourLabelSets(const Image<uint16_t>& labels, int v, int radius, uint64_t* sets) {
  std::vector<uint64_t>& columns = Scratch<uint64_t, 13>(size_t(labels.width) + 2 * size_t(radius));
  NeighbourLabelRow(labels.data.data(), labels.width, labels.height, v, radius, columns.data(),
                    sets);
}

namespace {

// atan2(y, x) to within 3e-6 rad: atan on [0, 1] as an odd polynomial of degree 11 (least-
// squares fit, largest error 1.8e-6 evaluated in float), extended by the octant and quadrant
// symmetries, with the sign of y as atan2 gives it.
inline float ApproximateAtan2(float y, float x) {
  const float ax = std::abs(x), ay = std::abs(y);
  const bool steep = ay > ax;
  const float q = steep ? ax / ay : ay / ax;
  const float q2 = q * q;
  float r = q * (0.999979834f +
                 q2 * (-0.33265547f +
                       q2 * (0.19367023f +
                             q2 * (-0.116650888f + q2 * (0.0528232288f + q2 * -0.0117703946f)))));
  r = steep ? 1.57079633f - r : r;
  r = x < 0.0f ? 3.14159265f - r : r;
  return std::copysign(r, y);
}

// shader::SphereBin of the normals of pixels first .. first + n - 1 (n <= kSphereBlock), or -1
// where this cannot tell it without the exact atan. The column is SphereBin's monotone map of
// the azimuth, so it is known when the azimuth +- kSlack (far above the approximation's and
// libm's errors) falls in one column: all but ~0.1 % of normals. Vectorises (the exact atan2
// call does not).
constexpr int kSphereBlock = 64;
// (VKSLAM_CPU_CLONES: compiled for the machine's vector width, the per-pixel functions
// flattened into the loop, kernels/core/cpu_clones_internal.h.)
VKSLAM_CPU_CLONES void SphereBinsWhereClear(const NormalMap& normals, int64_t first, int n,
                                            int rows, int cols, int* bins) {
  constexpr float kSlack = 2e-5f;
  const float per_radian = 0.15915494f * float(cols);  // as SphereBin
  auto column = [&](float azimuth) {
    const float x = (azimuth + 3.14159265f) * per_radian;
    // Clamped before the conversion (also a NaN, from a normal along the pole): the same
    // column as SphereBin's clamp after it.
    return std::min(int(x >= 0.0f ? std::min(x, float(cols)) : 0.0f), cols - 1);
  };
  for (int j = 0; j < n; ++j) {
    const vec3 normal = Xyz(normals.normals[size_t(first + j)]);
    const float t = dot(normal, shader::SpherePole());
    const float a = dot(normal, shader::SphereAxisA()), b = dot(normal, shader::SphereAxisB());
    const int row = std::clamp(int((t + 1.0f) * 0.5f * float(rows)), 0, rows - 1);
    const float azimuth = ApproximateAtan2(b, a);
    const int lo = column(azimuth - kSlack), hi = column(azimuth + kSlack);
    const bool clear = lo == hi && std::abs(a) + std::abs(b) >= 1e-3f;
    bins[j] = clear ? row * cols + lo : -1;
  }
}

}  // namespace

void VoteNormalSphereCpu(const NormalMap& normals, const shader::SphereGridPush& p, int threads,
                         std::vector<uint32_t>* counts) {
  const int rows = p.size_grid.z, cols = p.size_grid.w;
  const size_t bins = size_t(rows) * size_t(cols);
  const int64_t n = int64_t(normals.valid.size());
  std::vector<uint32_t> per_thread(bins * size_t(threads), 0u);
#pragma omp parallel num_threads(threads)
  {
    uint32_t* h = per_thread.data() + size_t(omp_get_thread_num()) * bins;
    int block_bins[kSphereBlock];
    const int64_t blocks = (n + kSphereBlock - 1) / kSphereBlock;
#pragma omp for schedule(static)
    for (int64_t b = 0; b < blocks; ++b) {
      const int64_t first = b * kSphereBlock;
      const int count = int(std::min<int64_t>(kSphereBlock, n - first));
      SphereBinsWhereClear(normals, first, count, rows, cols, block_bins);
      for (int j = 0; j < count; ++j) {
        const size_t i = size_t(first + j);
        if (!normals.valid[i]) continue;
        ++h[block_bins[j] >= 0 ? block_bins[j] : shader::SphereBin(Xyz(normals.normals[i]), rows, cols)];
      }
    }
  }
  SumHistograms(per_thread, bins, threads, counts);
}

namespace {

// The best mode (0-based, -1 for none) of pixels first .. first + n - 1 (n <= kModeBlock), with
// the pixels in the inner loop so that it vectorizes (modes are few, pixels many): the same
// ModeScore and tie rule (the first best mode) as the shader's loop over modes.
constexpr int kModeBlock = 64;
VKSLAM_CPU_CLONES void BestModes(const NormalMap& normals, int64_t first, int n,
                                 const std::vector<vec4>& modes, int num_modes, float cos_max,
                                 int* best_k) {
  float nx[kModeBlock], ny[kModeBlock], nz[kModeBlock], best[kModeBlock];
  for (int j = 0; j < n; ++j) {
    const Eigen::Vector4f& normal = normals.normals[size_t(first + j)];
    nx[j] = normal.x(), ny[j] = normal.y(), nz[j] = normal.z();
    best[j] = -1.0f;
    best_k[j] = -1;
  }
  for (int k = 0; k < num_modes; ++k) {
    const vec3 mode = Xyz(modes[size_t(k)]);
    for (int j = 0; j < n; ++j) {
      const float s = shader::ModeScore(vec3(nx[j], ny[j], nz[j]), mode, cos_max);
      const bool better = s > best[j];
      best[j] = better ? s : best[j];
      best_k[j] = better ? k : best_k[j];
    }
  }
}

}  // namespace

void AssignNormalModesCpu(const NormalMap& normals, const std::vector<vec4>& modes,
                          const shader::ClusterPush& p, int threads, ModeAssignment* out) {
  const int num_modes = p.size_modes.z, bins = p.size_modes.w;
  const float cos_max = p.cluster_range.x, bin_m = p.cluster_range.y, lowest = p.cluster_range.z;
  const size_t hist = size_t(num_modes) * size_t(bins);
  const int64_t n = int64_t(normals.valid.size());
  Reshape<uint8_t>(&out->mode, normals.width, normals.height, 0);
  std::vector<uint32_t>& per_thread = Scratch<uint32_t, 0>(hist * size_t(threads));
  std::vector<uint32_t>& per_thread_cm = Scratch<uint32_t, 1>(hist * size_t(threads));
  std::fill_n(per_thread.begin(), hist * size_t(threads), 0u);
  std::fill_n(per_thread_cm.begin(), hist * size_t(threads), 0u);
#pragma omp parallel num_threads(threads)
  {
    uint32_t* h = per_thread.data() + size_t(omp_get_thread_num()) * hist;
    uint32_t* h_cm = per_thread_cm.data() + size_t(omp_get_thread_num()) * hist;
    int block_best[kModeBlock];
    const int64_t blocks = (n + kModeBlock - 1) / kModeBlock;
#pragma omp for schedule(static)
    for (int64_t b = 0; b < blocks; ++b) {
      const int64_t first = b * kModeBlock;
      const int count = int(std::min<int64_t>(kModeBlock, n - first));
      BestModes(normals, first, count, modes, num_modes, cos_max, block_best);
      for (int j = 0; j < count; ++j) {
        const int64_t i = first + j;
        const int best_k = block_best[j];
        if (!normals.valid[size_t(i)] || best_k < 0) continue;
        out->mode.data[i] = uint8_t(best_k + 1);
        const vec3 point = Xyz(normals.points[i]);
        const float d = shader::PlaneOffset(Xyz(modes[best_k]), point);
        const size_t bin = size_t(best_k) * size_t(bins) + size_t(shader::OffsetBin(d, lowest, bin_m, bins));
        ++h[bin];
        h_cm[bin] += shader::DepthCentimetres(point.z);
      }
    }
  }
  SumHistograms(per_thread, hist, threads, &out->offset_counts);
  SumHistograms(per_thread_cm, hist, threads, &out->offset_depth_cm);
}

void AssignOffsetClassesCpu(const NormalMap& normals, const Image<uint8_t>& mode,
                            const std::vector<vec4>& modes, const std::vector<vec4>& peaks,
                            const shader::OffsetClassPush& p, int threads,
                            Image<uint16_t>* classes) {
  const int num_peaks = p.size_peaks.z;
  const vec4 model = p.tolerance;
  const float min_m = p.tolerance_min.x, step_per_z2 = p.tolerance_min.y;
  const int64_t n = int64_t(normals.valid.size());
  *classes = Image<uint16_t>(normals.width, normals.height, 0);
  // peaks: (mode, offset, 0, 0). The shader scans the whole list and skips other modes' peaks;
  // here each mode's peak indices are listed once, in the same order, so the winner is the same.
  std::vector<std::vector<int>> mode_peaks(modes.size() + 1);
  for (int j = 0; j < num_peaks; ++j) {
    const int m = int(peaks[size_t(j)].x);
    if (m >= 1 && m <= int(modes.size())) mode_peaks[size_t(m)].push_back(j);
  }
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int64_t i = 0; i < n; ++i) {
    const int m = mode.data[i];
    if (m == 0) continue;
    const vec3 point = Xyz(normals.points[i]);
    const float d = shader::PlaneOffset(Xyz(modes[m - 1]), point);
    const float tolerance = shader::DepthToleranceM(point.z, model, min_m, step_per_z2);
    // The best DistanceScore, the first of equal ones; peaks beyond the tolerance never win and
    // a single one within it wins whatever its score, so the scores (a division each) are
    // computed only where a second one is within it.
    float best = -1.0f;
    int best_j = -1, within = 0;
    for (const int j : mode_peaks[size_t(m)]) {
      const float distance = d - peaks[j].y;
      if (!(std::abs(distance) <= tolerance)) continue;
      if (++within == 1) {
        best_j = j;
        continue;
      }
      if (within == 2) best = shader::DistanceScore(d - peaks[best_j].y, tolerance);
      const float s = shader::DistanceScore(distance, tolerance);
      if (s > best) best = s, best_j = j;
    }
    if (best_j >= 0) classes->data[i] = uint16_t(best_j + 1);
  }
}

namespace {

// Any number of labels: the window's distinct labels kept as it slides along a row.
void ReassignSliding(const NormalMap& normals, const Image<uint16_t>& labels,
                     const std::vector<vec4>& planes, const shader::ReassignPush& p, int threads,
                     Image<uint16_t>* out) {
  const int w = p.size_planes.x, h = p.size_planes.y, radius = p.size_planes.w;
  const vec4 model = p.tolerance;
  const float min_m = p.limits.x, cos_max = p.limits.y, step_per_z2 = p.limits.z;
  *out = Image<uint16_t>(w, h, 0);
  const size_t labels_n = planes.size() + 1;
#pragma omp parallel num_threads(threads)
  {
    // The distinct labels of the (clipped) window as it slides along a row: how often each
    // label occurs in it, and the list of those that do (in no particular order: the winner
    // is the best score, then the lowest label, whatever order candidates are scored in, and
    // the shader scores every window pixel). A column enters and one leaves per pixel.
    std::vector<int> occurs(labels_n, 0), position(labels_n, 0);
    std::vector<uint16_t> present;
    present.reserve(labels_n);
    auto column = [&](int x, int y0, int y1, int delta) {
      for (int y = y0; y <= y1; ++y) {
        const uint16_t label = labels.data[size_t(y) * size_t(w) + size_t(x)];
        if (label == 0) continue;
        int& n = occurs[label];
        if (delta > 0 && n++ == 0) {
          position[label] = int(present.size());
          present.push_back(label);
        } else if (delta < 0 && --n == 0) {
          const uint16_t last = present.back();
          present[size_t(position[label])] = last;
          position[last] = position[label];
          present.pop_back();
        }
      }
    };
#pragma omp for schedule(static)
    for (int v = 0; v < h; ++v) {
      const int y0 = std::max(0, v - radius), y1 = std::min(h - 1, v + radius);
      for (int x = 0; x <= std::min(w - 1, radius); ++x) column(x, y0, y1, +1);
      for (int u = 0; u < w; ++u) {
        if (u > 0) {
          if (u - radius - 1 >= 0) column(u - radius - 1, y0, y1, -1);
          if (u + radius < w) column(u + radius, y0, y1, +1);
        }
        const size_t i = size_t(v) * size_t(w) + size_t(u);
        if (normals.points[i].w() == 0.f || present.empty()) continue;
        const vec3 point = Xyz(normals.points[i]);
        const float tolerance = shader::DepthToleranceM(point.z, model, min_m, step_per_z2);
        ReassignChoice choice(Xyz(normals.normals[i]), normals.valid[i] ? 1.0f : 0.0f, point,
                              tolerance, cos_max);
        for (const uint16_t label : present) choice.Offer(label, planes[label - 1u]);
        out->data[i] = uint16_t(choice.Label());
      }
      for (int x = std::max(0, w - radius - 1); x < w; ++x) column(x, y0, y1, -1);
    }
  }
}

// Row v's window label sets for ReassignBitSets: word k of pixel u's set at windows[k w + u],
// from label_bits (word k of each pixel's label as a bit set, k w h + i). Separable: each
// column's set is the OR of its rows' bits, a window's the OR of its columns', both as loops
// along the row that vectorize. columns: kWords (w + 2 radius) words of scratch.
VKSLAM_CPU_CLONES void WindowLabelSets(const uint64_t* __restrict label_bits, int w, int h, int v,
                                       int radius, int words, uint64_t* __restrict columns,
                                       uint64_t* __restrict windows) {
  const size_t padded = size_t(w) + 2 * size_t(radius);
  const int y0 = std::max(0, v - radius), y1 = std::min(h - 1, v + radius);
  for (int k = 0; k < words; ++k) {
    uint64_t* column = columns + size_t(k) * padded;  // zeros at both ends
    std::fill(column, column + padded, uint64_t(0));
    column += radius;
    for (int y = y0; y <= y1; ++y) {
      const uint64_t* row = label_bits + (size_t(k) * size_t(h) + size_t(y)) * size_t(w);
      for (int x = 0; x < w; ++x) column[x] |= row[x];
    }
    uint64_t* window = windows + size_t(k) * size_t(w);
    std::fill(window, window + w, uint64_t(0));
    for (int dx = -radius; dx <= radius; ++dx) {
      for (int u = 0; u < w; ++u) window[u] |= column[u + dx];
    }
  }
}

// Up to 64 kWords - 1 labels: the window's labels as a bit set (WindowLabelSets; no branches for
// the common windows of one label).
template <int kWords>
void ReassignBitSets(const NormalMap& normals, const Image<uint16_t>& labels,
                     const std::vector<vec4>& planes, const shader::ReassignPush& p, int threads,
                     Image<uint16_t>* out) {
  using Set = std::array<uint64_t, kWords>;
  const int w = p.size_planes.x, h = p.size_planes.y, radius = p.size_planes.w;
  const vec4 model = p.tolerance;
  const float min_m = p.limits.x, cos_max = p.limits.y, step_per_z2 = p.limits.z;
  *out = Image<uint16_t>(w, h, 0);
  const int64_t n = int64_t(w) * int64_t(h);
  uint64_t* label_bits = Scratch<uint64_t, 12>(kWords * size_t(n)).data();
#pragma omp parallel num_threads(threads)
  {
    // Each pixel's label as a bit of word label / 64 (label 0, no plane, as none).
#pragma omp for schedule(static)
    for (int64_t i = 0; i < n; ++i) {
      const int label = labels.data[size_t(i)];
      for (int k = 0; k < kWords; ++k) {
        const bool in_word = label != 0 && label >> 6 == k;
        label_bits[size_t(k) * size_t(n) + size_t(i)] = in_word ? uint64_t(1) << (label & 63) : 0u;
      }
    }
    std::vector<uint64_t> columns(kWords * (size_t(w) + 2 * size_t(radius)));
    std::vector<uint64_t> windows(kWords * size_t(w));
#pragma omp for schedule(static)
    for (int v = 0; v < h; ++v) {
      WindowLabelSets(label_bits, w, h, v, radius, kWords, columns.data(), windows.data());
      for (int u = 0; u < w; ++u) {
        const size_t i = size_t(v) * size_t(w) + size_t(u);
        if (normals.points[i].w() == 0.f) continue;
        Set set;
        uint64_t any = 0;
        for (int k = 0; k < kWords; ++k) {
          set[size_t(k)] = windows[size_t(k) * size_t(w) + size_t(u)];
          any |= set[size_t(k)];
        }
        if (any == 0) continue;
        const vec3 point = Xyz(normals.points[i]);
        const float tolerance = shader::DepthToleranceM(point.z, model, min_m, step_per_z2);
        ReassignChoice choice(Xyz(normals.normals[i]), normals.valid[i] ? 1.0f : 0.0f, point,
                              tolerance, cos_max);
        for (int k = 0; k < kWords; ++k) {
          for (uint64_t bits = set[size_t(k)]; bits != 0; bits &= bits - 1) {
            const int label = 64 * k + __builtin_ctzll(bits);
            choice.Offer(label, planes[size_t(label) - 1u]);
          }
        }
        out->data[i] = uint16_t(choice.Label());
      }
    }
  }
}

}  // namespace

void ReassignToPlanesCpu(const NormalMap& normals, const Image<uint16_t>& labels,
                         const std::vector<vec4>& planes, const shader::ReassignPush& p,
                         int threads, Image<uint16_t>* out) {
  // Candidates are scored best first, then lowest label, so the order they are found in (bit
  // order here, arrival order in the sliding window) does not change the winner.
  const size_t labels_n = planes.size() + 1;
  if (labels_n <= 64) return ReassignBitSets<1>(normals, labels, planes, p, threads, out);
  if (labels_n <= 128) return ReassignBitSets<2>(normals, labels, planes, p, threads, out);
  if (labels_n <= 256) return ReassignBitSets<4>(normals, labels, planes, p, threads, out);
  ReassignSliding(normals, labels, planes, p, threads, out);
}

// Stage 7 for rows v_begin .. v_end - 1 (see RefinePlaneLabelsCpu): compiled for several
// instruction sets like the normal bands (FMA and wider vectors for the distance tests and
// the moments), picked at load time.
struct RefineRows {
  const NormalMap& full;
  const std::vector<vec4>& planes;
  const shader::RefinePush& p;
  const std::vector<uint16_t>& candidates;
  const std::vector<uint8_t>& candidate_count;
  const std::vector<uint8_t>& distance_only;
  // The coarse normals as five planes of cw x ch floats (x, y, z, curvature, valid as 1 or 0),
  // for pixel loops that read their cells' normals as vectors.
  const float* cell_normals;
  size_t stride;
  Image<uint16_t>* out;
};

// Where stage 7 reads a row's full-resolution pixels: a NormalMap's row, or a row the normals
// twin hands over (NormalRowView) with the same values.
struct MapRowSource {
  const NormalMap& map;
  size_t base;  // index of the row's first pixel
  bool HasPoint(int u) const { return map.points[base + size_t(u)].w() != 0.f; }
  vec3 Point(int u) const { return Xyz(map.points[base + size_t(u)]); }
  Eigen::Vector4f Point4(int u) const { return map.points[base + size_t(u)]; }
  vec3 Normal(int u) const { return Xyz(map.normals[base + size_t(u)]); }
  float Valid(int u) const { return map.valid[base + size_t(u)] ? 1.0f : 0.0f; }
};
struct ViewRowSource {
  const NormalRowView& row;
  bool HasPoint(int u) const { return row.z[u] > 0.0f; }  // as the map's w (StorePointRow)
  vec3 Point(int u) const { return vec3(row.x[u], row.y[u], row.z[u]); }
  Eigen::Vector4f Point4(int u) const { return Eigen::Vector4f(row.x[u], row.y[u], row.z[u], 1.f); }
  vec3 Normal(int u) const { return vec3(row.nx[u], row.ny[u], row.nz[u]); }
  // As the map's valid flag: a valid normal is a unit vector, an invalid one exactly zero.
  float Valid(int u) const {
    return (row.nx[u] != 0.0f || row.ny[u] != 0.0f || row.nz[u] != 0.0f) ? 1.0f : 0.0f;
  }
};

// Whether cell b takes the same candidates as cell a through LabelByCandidates: the same list,
// and not a one-plane distance-only cell (RefineRow's faster run).
inline bool SharesCandidates(const RefineRows& job, size_t a, size_t b) {
  const int count = job.candidate_count[a];
  if (job.candidate_count[b] != count || (count == 1 && job.distance_only[b])) return false;
  const uint16_t* list_a = job.candidates.data() + a * job.stride;
  const uint16_t* list_b = job.candidates.data() + b * job.stride;
  return std::equal(list_a, list_a + count, list_b);
}

// Labels of pixels first .. first + n - 1 (n <= kCandidateBlock) of a row of cell row cv, whose
// cells share one list of `count` candidates: the shader's choice per pixel (RefineNormalCheck
// against the pixel's own cell, then the best PlaneScore, ties to the lower label), candidate by
// candidate with the pixels in the inner loops, so that they vectorize (the block's arrays are
// local, so the compiler knows they alias nothing). Pixels without a point get 0.
// The loops run over a whole number of kCandidateVector pixels (moved left at the row's end), as
// shorter ones would fall to the scalar remainder loop; the pixels added are not written.
constexpr int kCandidateBlock = 64;
constexpr int kCandidateVector = 16;  // floats in the widest clone's vector
template <typename Source>
inline void LabelByCandidates(const RefineRows& job, int cv, int first, int n, const Source& full,
                              const uint16_t* list, int count, uint16_t* labels) {
  const shader::RefinePush& p = job.p;
  const int w = p.size.x, level = p.shape.x, cw = p.size.z;
  const vec4 model = p.tolerance;
  const float min_m = p.limits.x, cos_max = p.limits.y, cos_agree = p.limits.z;
  const float cos_edge = p.limits.w, edge_min_curvature = p.edge.x, step_per_z2 = p.edge.y;
  const int m = std::min(w, (n + kCandidateVector - 1) / kCandidateVector * kCandidateVector);
  const int begin = std::min(first, w - m);  // pixels begin .. begin + m - 1 are computed
  float check[4][kCandidateBlock], tolerance[kCandidateBlock], best[kCandidateBlock];
  int best_label[kCandidateBlock];
  const size_t cells = size_t(cw) * size_t(p.size.w);
  const float* cell_row = job.cell_normals + size_t(cv) * size_t(cw);
  for (int j = 0; j < m; ++j) {
    const int u = begin + j;
    // The pixel's cell (the last cell also takes the columns past cw << level).
    const float* cell = cell_row + std::min(u >> level, cw - 1);
    const vec4 coarse(cell[0], cell[cells], cell[2 * cells], cell[3 * cells]);
    const vec4 c = shader::RefineNormalCheck(full.Normal(u), full.Valid(u), coarse, cell[4 * cells],
                                             cos_agree, cos_max, cos_edge, edge_min_curvature);
    check[0][j] = c.x, check[1][j] = c.y, check[2][j] = c.z, check[3][j] = c.w;
    tolerance[j] = shader::DepthToleranceM(full.Point(u).z, model, min_m, step_per_z2);
    best[j] = -1.0f;
    best_label[j] = 0;
  }
  for (int k = 0; k < count; ++k) {
    const int label = list[k];
    const vec4 plane = job.planes[size_t(label) - 1];
    for (int j = 0; j < m; ++j) {
      const vec3 normal(check[0][j], check[1][j], check[2][j]);
      const float s =
          shader::PlaneScore(normal, 1.0f, full.Point(begin + j), plane, tolerance[j], check[3][j]);
      // KeepBest as selects.
      const bool better = s > best[j] || (s == best[j] && s >= 0.0f && label < best_label[j]);
      best[j] = better ? s : best[j];
      best_label[j] = better ? label : best_label[j];
    }
  }
  for (int u = first; u < first + n; ++u) {
    const int j = u - begin;
    labels[u] = full.HasPoint(u) && best[j] >= 0.0f ? uint16_t(best_label[j]) : uint16_t(0);
  }
}

template <typename Source>
inline void RefineRow(const RefineRows& job, int v, const Source& full,
                      std::vector<SegmentMoments>* mine) {
  const std::vector<vec4>& planes = job.planes;
  const shader::RefinePush& p = job.p;
  const std::vector<uint16_t>& candidates = job.candidates;
  const std::vector<uint8_t>& candidate_count = job.candidate_count;
  const std::vector<uint8_t>& distance_only = job.distance_only;
  const size_t stride = job.stride;
  const int w = p.size.x, cw = p.size.z, ch = p.size.w;
  const int level = p.shape.x;
  const vec4 model = p.tolerance;
  const float min_m = p.limits.x, step_per_z2 = p.edge.y;
  const int cv = std::min(v >> level, ch - 1);
  uint16_t* row = job.out->data.data() + size_t(v) * size_t(w);
  // The moments of the pixels labelled, in raster order (as AccumulateSegmentMoments).
  std::optional<RowMoments> sums;
  if (mine != nullptr) sums.emplace(mine, v);
  auto add_moments = [&](int u_begin, int u_end) {
    for (int u = u_begin; u < u_end; ++u) {
      if (row[u] != 0) sums->Add(u, row[u], full.Point4(u));
    }
  };
  for (int cu = 0; cu < cw; ++cu) {
    size_t c = size_t(cv) * size_t(cw) + size_t(cu);
    const int count = candidate_count[c];
    // The last cell also takes the columns past cw << level (a rounded-down coarse width).
    const int u_begin = cu << level;
    int u_end = cu == cw - 1 ? w : std::min(w, (cu + 1) << level);
    if (count == 0) {  // every pixel of the row is written: *out is not cleared first
      std::fill(row + u_begin, row + u_end, uint16_t(0));
      continue;
    }
    const uint16_t* list = candidates.data() + c * stride;
    if (count == 1 && distance_only[c]) {
      // Most pixels: one plane and distance alone, over the run of cells that share both.
      const uint16_t label = list[0];
      while (cu + 1 < cw && candidate_count[c + 1] == 1 && distance_only[c + 1] &&
             candidates[(c + 1) * stride] == label) {
        ++cu, ++c;
        u_end = cu == cw - 1 ? w : std::min(w, (cu + 1) << level);
      }
      const vec4 plane = planes[size_t(label) - 1];
      // The labels first, in a loop that vectorizes; then the span's moments, pixel by pixel
      // in the same order as add_moments would add them.
      for (int u = u_begin; u < u_end; ++u) {
        const vec3 point = full.Point(u);
        const float tolerance = shader::DepthToleranceM(point.z, model, min_m, step_per_z2);
        const bool ok =
            full.HasPoint(u) && std::abs(shader::PlaneDistance(plane, point)) <= tolerance;
        row[u] = ok ? label : uint16_t(0);
      }
      if (sums) sums->AddSpan(u_begin, u_end, label, row, [&](int u) { return full.Point4(u); });
      continue;
    }
    // Pixels whose normals may matter: the run of cells with this list, at once.
    while (cu + 1 < cw && SharesCandidates(job, c, c + 1)) {
      ++cu, ++c;
      u_end = cu == cw - 1 ? w : std::min(w, (cu + 1) << level);
    }
    for (int first = u_begin; first < u_end; first += kCandidateBlock) {
      LabelByCandidates(job, cv, first, std::min(kCandidateBlock, u_end - first), full, list, count,
                        row);
    }
    if (sums) add_moments(u_begin, u_end);
  }
}

VKSLAM_CPU_CLONES void RefineRowRange(const RefineRows& job, int v_begin, int v_end,
                                      std::vector<SegmentMoments>* mine) {
  const size_t w = size_t(job.p.size.x);
  for (int v = v_begin; v < v_end; ++v) RefineRow(job, v, MapRowSource{job.full, size_t(v) * w}, mine);
}

// Stage 7 on the rows the normals twin computes, one at a time.
class RefineRowSink : public NormalRowSink {
 public:
  RefineRowSink(const RefineRows& job, std::vector<SegmentMoments>* mine) : job_(job), mine_(mine) {}
  void Row(int v, const NormalRowView& row) override { RefineViewRow(job_, v, row, mine_); }

 private:
  VKSLAM_CPU_CLONES static void RefineViewRow(const RefineRows& job, int v,
                                              const NormalRowView& row,
                                              std::vector<SegmentMoments>* mine) {
    RefineRow(job, v, ViewRowSource{row}, mine);
  }
  const RefineRows& job_;
  std::vector<SegmentMoments>* mine_;
};

namespace {

// Stage 7's per-cell plan (candidates, facing, distance-only) for the rows to use, and *out
// and *moments sized; then `rows(job, t, n)` on each of the `threads` threads.
template <typename Rows>
void RunRefine(const NormalMap& full, const NormalMap& coarse,
               const Image<uint16_t>& coarse_labels, const std::vector<vec4>& planes,
               const shader::RefinePush& p, int threads, Image<uint16_t>* out,
               std::vector<std::vector<SegmentMoments>>* moments, const Rows& rows) {
  const int w = p.size.x, h = p.size.y, cw = p.size.z, ch = p.size.w;
  const int radius = p.shape.y;
  const float cos_max = p.limits.y, edge_min_curvature = p.edge.x;
  // The distinct labels around each coarse cell, once per cell instead of once per pixel (the
  // winner does not depend on the order candidates are scored in: best score, then lowest
  // label, as the shader's loop).
  const int span = 2 * radius + 1;
  const size_t stride = size_t(span) * size_t(span);
  std::vector<uint16_t>& candidates = Scratch<uint16_t, 2>(size_t(cw) * size_t(ch) * stride);
  std::vector<uint8_t>& candidate_count = Scratch<uint8_t, 3>(size_t(cw) * size_t(ch));
  // Per cell: whether distance alone decides there: the cell's normal is invalid, or the cell is
  // flat and faces every candidate, so no pixel's own normal can change the outcome
  // (RefineNormalCheck gives either no check or the cell's normal, which passes) and it is not
  // read (RefineNormalCells names the others).
  std::vector<uint8_t>& distance_only = Scratch<uint8_t, 9>(size_t(cw) * size_t(ch));
  const size_t cells = size_t(cw) * size_t(ch);
  float* cell_normals = Scratch<float, 10>(5 * cells).data();
  const bool few_labels = planes.size() + 1 <= 64;
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int cv = 0; cv < ch; ++cv) {
    std::vector<uint64_t>& sets = Scratch<uint64_t, 14>(few_labels ? size_t(cw) : 0);
    if (few_labels) NeighbourLabelSets(coarse_labels, cv, radius, sets.data());
    for (int cu = 0; cu < cw; ++cu) {
      const size_t c = size_t(cv) * size_t(cw) + size_t(cu);
      uint16_t* list = candidates.data() + c * stride;
      int count = 0;
      if (few_labels) {  // as a bit set, listed in increasing label order
        for (uint64_t set = sets[size_t(cu)]; set != 0; set &= set - 1) {
          list[count++] = uint16_t(__builtin_ctzll(set));
        }
      } else {
        for (int y = std::max(0, cv - radius); y <= std::min(ch - 1, cv + radius); ++y) {
          for (int x = std::max(0, cu - radius); x <= std::min(cw - 1, cu + radius); ++x) {
            const uint16_t label = coarse_labels.data[size_t(y) * size_t(cw) + size_t(x)];
            if (label != 0 && std::find(list, list + count, label) == list + count) list[count++] = label;
          }
        }
      }
      candidate_count[c] = uint8_t(count);
      const Eigen::Vector4f& n = coarse.normals[c];
      bool all = true;
      for (int k = 0; k < count; ++k) {
        all &= shader::PlaneFacing(vec3(n.x(), n.y(), n.z()), 1.0f, planes[size_t(list[k]) - 1], cos_max);
      }
      distance_only[c] = !coarse.valid[c] || (all && n.w() < edge_min_curvature);
      for (int k = 0; k < 4; ++k) cell_normals[size_t(k) * cells + c] = n[k];
      cell_normals[4 * cells + c] = coarse.valid[c] ? 1.0f : 0.0f;
    }
  }
  out->width = w, out->height = h;
  out->data.resize(size_t(w) * size_t(h));  // RefineRow writes every pixel
  const RefineRows job{full,          planes,       p,      candidates, candidate_count,
                       distance_only, cell_normals, stride, out};
  if (moments != nullptr) {
    // Fixed bands (kMomentBands), so the double sums do not depend on the thread count.
    const int bands = std::min(kMomentBands, std::max(1, h));
    moments->assign(size_t(bands), std::vector<SegmentMoments>(planes.size() + 1));
#pragma omp parallel for num_threads(threads) schedule(static, 1)
    for (int b = 0; b < bands; ++b) rows(job, StaticRows(h, b, bands), &(*moments)[size_t(b)]);
    return;
  }
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num();
    rows(job, StaticRows(h, t, omp_get_num_threads()), nullptr);
  }
}

}  // namespace

void RefinePlaneLabelsCpu(const NormalMap& full, const NormalMap& coarse,
                          const Image<uint16_t>& coarse_labels, const std::vector<vec4>& planes,
                          const shader::RefinePush& p, int threads, Image<uint16_t>* out,
                          std::vector<std::vector<SegmentMoments>>* moments) {
  RunRefine(full, coarse, coarse_labels, planes, p, threads, out, moments,
            [](const RefineRows& job, RowRange rows, std::vector<SegmentMoments>* mine) {
              RefineRowRange(job, rows.begin, rows.end, mine);
            });
}

void RefineFromDepthCpu(const RawDepth& depth, const shader::NormalsPush& normals_push,
                        const shader::NormalsCellPush& mask, const uint8_t* cells,
                        NormalMethod method, const NormalMap& coarse,
                        const Image<uint16_t>& coarse_labels, const std::vector<vec4>& planes,
                        const shader::RefinePush& p, int threads, Image<uint16_t>* out,
                        std::vector<std::vector<SegmentMoments>>* moments) {
  // Each thread's rows go through the normals twin and straight into stage 7: no map of 10 MB
  // is written and read back. (`coarse` stands in for the full map the rows replace.)
  RunRefine(coarse, coarse, coarse_labels, planes, p, threads, out, moments,
            [&](const RefineRows& job, RowRange rows, std::vector<SegmentMoments>* mine) {
              RefineRowSink sink(job, mine);
              ComputeNormalRowsCpu(depth, normals_push, mask, cells, method, rows.begin,
                                   rows.end, &sink);
            });
}

}  // namespace internal
}  // namespace vkslam
