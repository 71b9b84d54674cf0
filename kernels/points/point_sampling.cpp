// Validates the sampling inputs once, dispatches the per-point kernels to the chosen backend,
// and does the small host steps both backends share: keep masks to indices, normal-space quotas,
// the top-count and LOAM selections.
#include "vkslam/kernels/points/point_sampling.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/kernels/points/point_kernels_backends.h"

namespace vkslam {
namespace {

// Indices are int32 and the shaders index points with int.
void CheckCount(const char* call, size_t n) {
  if (n > size_t(std::numeric_limits<int32_t>::max() - 31)) {
    throw Error(Error::Category::kUnsupported, std::string(call) + ": " + std::to_string(n) +
                                                   " points exceed the int32 index range");
  }
}

std::vector<int32_t> IndicesFromMask(const std::vector<uint32_t>& words, size_t n) {
  std::vector<int32_t> out;
  size_t kept = 0;
  for (uint32_t w : words) kept += size_t(__builtin_popcount(w));
  out.reserve(kept);
  for (size_t w = 0; w < words.size(); ++w) {
    for (uint32_t bits = words[w]; bits != 0; bits &= bits - 1) {
      const size_t i = 32 * w + size_t(__builtin_ctz(bits));
      if (i < n) out.push_back(int32_t(i));
    }
  }
  return out;
}

// ceil(p 2^32) - 1 for p in (0, 1]: the hash limit that keeps a point with probability p.
uint32_t HashLimit(double p) {
  const double scaled = std::ceil(p * 4294967296.0) - 1.0;
  return uint32_t(std::clamp(scaled, 0.0, 4294967295.0));
}

void CheckCurvature(const char* call, const std::vector<float>& curvature) {
  for (size_t i = 0; i < curvature.size(); ++i) {
    if (!std::isfinite(curvature[i])) {
      ThrowInvalidArgument(std::string(call) + ": curvature " + std::to_string(i) + " is not finite");
    }
  }
}

// LOAM's per-segment selection on one ring: candidates in `order`, taken while `take` holds.
template <typename Take>
void TakeSpaced(const std::vector<int32_t>& order, const std::vector<float>& c, int max_count,
                int ring_begin, int width, int half_window, Take take,
                std::vector<uint8_t>* blocked, std::vector<int32_t>* out) {
  int taken = 0;
  for (int32_t i : order) {
    if (taken >= max_count || !take(c[size_t(i)])) break;
    if ((*blocked)[size_t(i)]) continue;
    out->push_back(i);
    ++taken;
    const int column = i - ring_begin;
    for (int j = std::max(0, column - half_window); j <= std::min(width - 1, column + half_window);
         ++j) {
      (*blocked)[size_t(ring_begin + j)] = 1;
    }
  }
}

}  // namespace

std::vector<uint32_t> internal::NormalSpaceCellRule(const std::vector<uint32_t>& counts,
                                                    size_t target) {
  const size_t total = std::accumulate(counts.begin(), counts.end(), size_t(0));
  std::vector<size_t> quota(counts.begin(), counts.end());
  if (target < total) {
    // Largest q with sum min(count, q) <= target (the sum grows with q), by bisection.
    size_t lo = 0, hi = *std::max_element(counts.begin(), counts.end());
    auto filled = [&counts](size_t q) {
      size_t sum = 0;
      for (uint32_t c : counts) sum += std::min<size_t>(c, q);
      return sum;
    };
    while (lo < hi) {
      const size_t mid = lo + (hi - lo + 1) / 2;
      if (filled(mid) <= target) {
        lo = mid;
      } else {
        hi = mid - 1;
      }
    }
    size_t spare = target - filled(lo);
    for (size_t c = 0; c < counts.size(); ++c) {
      quota[c] = std::min<size_t>(counts[c], lo);
      if (spare > 0 && counts[c] > lo) {
        ++quota[c];
        --spare;
      }
    }
  }
  std::vector<uint32_t> rule(2 * counts.size(), 0u);
  for (size_t c = 0; c < counts.size(); ++c) {
    if (quota[c] == 0) continue;
    rule[2 * c] = 1u;
    rule[2 * c + 1] = quota[c] >= counts[c] ? 0xffffffffu : HashLimit(double(quota[c]) / counts[c]);
  }
  return rule;
}

std::string NormalSpaceOptions::Validate() const {
  return FieldCheck("NormalSpaceOptions")
      .InRange("cells_per_face_side", cells_per_face_side, 1, 16)
      .problem();
}

std::string LoamOptions::Validate() const {
  return FieldCheck("LoamOptions")
      .Rule(half_window >= 1, "half_window", std::to_string(half_window), "must be >= 1")
      .Rule(segments >= 1, "segments", std::to_string(segments), "must be >= 1")
      .Rule(max_edges_per_segment >= 0, "max_edges_per_segment",
            std::to_string(max_edges_per_segment), "must be >= 0")
      .Rule(max_planar_per_segment >= 0, "max_planar_per_segment",
            std::to_string(max_planar_per_segment), "must be >= 0")
      .Rule(std::isfinite(edge_threshold), "edge_threshold", edge_threshold, "must be finite")
      .Rule(std::isfinite(planar_threshold), "planar_threshold", planar_threshold, "must be finite")
      .problem();
}

std::vector<int32_t> SampleUniform(size_t point_count, int stride) {
  if (stride < 1) ThrowInvalidArgument("SampleUniform: stride = " + std::to_string(stride) + " must be >= 1");
  CheckCount("SampleUniform", point_count);
  std::vector<int32_t> out;
  out.reserve((point_count + size_t(stride) - 1) / size_t(stride));
  for (size_t i = 0; i < point_count; i += size_t(stride)) out.push_back(int32_t(i));
  return out;
}

std::vector<int32_t> SampleRandom(Context& context, size_t point_count, float fraction,
                                  uint32_t seed) {
  if (!(fraction > 0.0f && fraction <= 1.0f)) {
    std::ostringstream s;
    s << "SampleRandom: fraction = " << fraction << " must be in (0, 1]";
    ThrowInvalidArgument(s.str());
  }
  CheckCount("SampleRandom", point_count);
  if (point_count == 0) return {};
  const uint32_t limit = HashLimit(double(fraction));
  std::vector<uint32_t> words(internal::KeepWords(point_count));
  if (context.backend() == Backend::kVulkan) {
    internal::RandomKeepVulkan(*context.vulkan(), point_count, seed, limit, words.data());
  } else {
    internal::RandomKeepCpu(point_count, seed, limit, context.cpu_threads(), words.data());
  }
  return IndicesFromMask(words, point_count);
}

std::vector<int32_t> SampleNormalSpace(Context& context,
                                       const std::vector<Eigen::Vector3f>& normals,
                                       const NormalSpaceOptions& options) {
  ThrowIfInvalid(options.Validate());
  CheckCount("SampleNormalSpace", normals.size());
  for (size_t i = 0; i < normals.size(); ++i) {
    if (!normals[i].allFinite()) {
      ThrowInvalidArgument("SampleNormalSpace: normal " + std::to_string(i) + " is not finite");
    }
  }
  if (normals.empty() || options.target_count == 0) return {};
  const internal::NormalSpaceRule rule{options.cells_per_face_side, options.seed};
  std::vector<uint32_t> words(internal::KeepWords(normals.size()));
  if (context.backend() == Backend::kVulkan) {
    internal::NormalSpaceVulkan(*context.vulkan(), normals.data(), normals.size(), rule,
                                options.target_count, words.data());
  } else {
    internal::NormalSpaceCpu(normals.data(), normals.size(), rule, options.target_count,
                             context.cpu_threads(), words.data());
  }
  return IndicesFromMask(words, normals.size());
}

std::vector<int32_t> SampleByCurvature(Context& context, const std::vector<float>& curvature,
                                       float min_curvature) {
  if (!std::isfinite(min_curvature)) ThrowInvalidArgument("SampleByCurvature: min_curvature is not finite");
  CheckCount("SampleByCurvature", curvature.size());
  CheckCurvature("SampleByCurvature", curvature);
  if (curvature.empty()) return {};
  std::vector<uint32_t> words(internal::KeepWords(curvature.size()));
  if (context.backend() == Backend::kVulkan) {
    internal::CurvatureKeepVulkan(*context.vulkan(), curvature.data(), curvature.size(),
                                  min_curvature, words.data());
  } else {
    internal::CurvatureKeepCpu(curvature.data(), curvature.size(), min_curvature,
                               context.cpu_threads(), words.data());
  }
  return IndicesFromMask(words, curvature.size());
}

std::vector<int32_t> SampleHighestCurvature(const std::vector<float>& curvature, size_t count) {
  CheckCount("SampleHighestCurvature", curvature.size());
  CheckCurvature("SampleHighestCurvature", curvature);
  std::vector<int32_t> order(curvature.size());
  std::iota(order.begin(), order.end(), 0);
  if (count < order.size()) {
    auto higher = [&curvature](int32_t a, int32_t b) {
      return curvature[size_t(a)] != curvature[size_t(b)]
                 ? curvature[size_t(a)] > curvature[size_t(b)]
                 : a < b;
    };
    std::nth_element(order.begin(), order.begin() + std::ptrdiff_t(count), order.end(), higher);
    order.resize(count);
  }
  std::sort(order.begin(), order.end());
  return order;
}

LoamFeatures SelectLoamFeatures(Context& context, const PointCloud& ring_scan,
                                const LoamOptions& o) {
  PointCloudRequirements requirements;
  requirements.min_points = 0;
  requirements.finite_points = false;
  CheckPointCloud(ring_scan, "SelectLoamFeatures ring scan", requirements);
  ThrowIfInvalid(o.Validate());
  const size_t n = ring_scan.size();
  CheckCount("SelectLoamFeatures", n);
  LoamFeatures out;
  if (n == 0) return out;
  const int width = ring_scan.width;
  out.smoothness.resize(n);
  if (context.backend() == Backend::kVulkan) {
    internal::LoamSmoothnessVulkan(*context.vulkan(), ring_scan.points.data(), n, width,
                                   o.half_window, out.smoothness.data());
  } else {
    internal::LoamSmoothnessCpu(ring_scan.points.data(), n, width, o.half_window,
                                context.cpu_threads(), out.smoothness.data());
  }
  const std::vector<float>& c = out.smoothness;
  std::vector<uint8_t> blocked(n, 0);
  std::vector<int32_t> order;
  for (int ring = 0; ring < ring_scan.height; ++ring) {
    const int ring_begin = ring * width;
    for (int segment = 0; segment < o.segments; ++segment) {
      const int begin = int(int64_t(width) * segment / o.segments);
      const int end = int(int64_t(width) * (segment + 1) / o.segments);
      order.clear();
      for (int u = begin; u < end; ++u) {
        if (c[size_t(ring_begin + u)] >= 0.0f) order.push_back(ring_begin + u);
      }
      // Decreasing c, ties by index: edges from the front, planar points from the back.
      std::sort(order.begin(), order.end(), [&c](int32_t a, int32_t b) {
        return c[size_t(a)] != c[size_t(b)] ? c[size_t(a)] > c[size_t(b)] : a < b;
      });
      TakeSpaced(
          order, c, o.max_edges_per_segment, ring_begin, width, o.half_window,
          [&o](float v) { return v > o.edge_threshold; }, &blocked, &out.edges);
      std::sort(order.begin(), order.end(), [&c](int32_t a, int32_t b) {
        return c[size_t(a)] != c[size_t(b)] ? c[size_t(a)] < c[size_t(b)] : a < b;
      });
      TakeSpaced(
          order, c, o.max_planar_per_segment, ring_begin, width, o.half_window,
          [&o](float v) { return v < o.planar_threshold; }, &blocked, &out.planar);
    }
  }
  std::sort(out.edges.begin(), out.edges.end());
  std::sort(out.planar.begin(), out.planar.end());
  return out;
}

}  // namespace vkslam
