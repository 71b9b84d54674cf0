// Shared fixtures of the plane-extraction stage tests (kernels/image/planes.h), one file per stage
// or group of stages beside this header: synthetic normal maps with known planes, the parity
// tolerances, the CPU-derived inputs that let each stage be compared on its own, and the
// backend and parity fixtures.
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iostream>
#include <numeric>
#include <string>
#include <vector>

#include "vkslam/kernels/image/planes.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {

const PinholeIntrinsics kK = TumFreiburg1Intrinsics();

// Parity tolerances, CPU vs Vulkan, as fractions of the pixels concerned. Both backends run the
// same float functions of shaders/common/planes.glsl on identical inputs; what may differ is a
// device's atan / division / floor in the last bit, which moves a pixel only when it sits on a
// bin edge or a score tie. Measured on lavapipe, per VGA frame (~229k normals): 2-3 sphere votes
// in the neighbouring column (atan at a column edge, ~1e-5), 0 elsewhere. 1e-4 leaves a GPU
// with less exact transcendentals ~25 such pixels per frame.
constexpr double kHistogramMovedFraction = 1e-4;  // votes in another bin / votes cast
constexpr double kLabelMismatchFraction = 1e-4;   // pixels labelled differently / pixels

inline NormalOptions Covariance5() {
  NormalOptions o;
  o.method = NormalMethod::kCovariance;
  o.window = 5;
  return o;
}

inline float Rad(float deg) { return deg * float(M_PI) / 180.f; }

// ---- synthetic normal maps ------------------------------------------------------------

// Two planes seen by kK: the left half of the image on z = 1.5025 m (normal (0, 0, -1)), the
// right half on a plane tilted 45 degrees about y with offset 1.2025 m. The offsets sit in the
// middle of 5 mm bins of the default OffsetHistogramRange, far from any bin edge. Every 7th
// pixel has no normal and every 11th no point either.
struct TwoPlanes {
  NormalMap map;
  Eigen::Vector3f n_left{0.f, 0.f, -1.f};
  Eigen::Vector3f n_right = Eigen::Vector3f(1.f, 0.f, -1.f).normalized();
  float d_left = 1.5025f, d_right = 1.2025f;
  int valid = 0;
  int valid_left = 0;
};

inline TwoPlanes MakeTwoPlanes(int w, int h) {
  TwoPlanes s;
  NormalMap& m = s.map;
  m.width = w;
  m.height = h;
  m.points.assign(size_t(w) * h, Eigen::Vector4f::Zero());
  m.normals.assign(size_t(w) * h, Eigen::Vector4f::Zero());
  m.valid.assign(size_t(w) * h, 0);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const size_t i = size_t(v) * w + u;
      if (i % 11 == 5) continue;  // no depth
      const bool left = u < w / 2;
      const Eigen::Vector3f n = left ? s.n_left : s.n_right;
      const float d = left ? s.d_left : s.d_right;
      const Eigen::Vector3f ray((u - kK.cx) / kK.fx, (v - kK.cy) / kK.fy, 1.f);
      const Eigen::Vector3f p = ray * (d / -n.dot(ray));  // n . p + d = 0
      m.points[i] << p, 1.f;
      if (i % 7 == 3) continue;  // a point without a normal
      m.normals[i] << n, 0.f;
      m.valid[i] = 1;
      ++s.valid;
      s.valid_left += left;
    }
  }
  return s;
}

inline int OffsetBinOf(float d, const OffsetHistogramRange& r) {
  return std::clamp(int(std::floor((d - r.lowest_m) / r.bin_m)), 0, r.bins - 1);
}

inline uint64_t Sum(const std::vector<uint32_t>& v) {
  return std::accumulate(v.begin(), v.end(), uint64_t(0));
}

// The stages on one backend (CPU or Vulkan): instantiated once, in planes_stages_test.cpp, for
// every file's TEST_P.
class PlaneStagesTest : public BackendTest {};

inline void ExpectInvalid(const std::function<void()>& call, const std::string& fragment) {
  try {
    call();
    ADD_FAILURE() << "expected an error containing '" << fragment << "'";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), Error::Category::kInvalidArgument) << e.what();
    EXPECT_THAT(e.what(), ::testing::HasSubstr(fragment));
  }
}

// ---- CPU vs Vulkan parity on real frames -------------------------------------------------

// Inputs for the later stages derived from the CPU results, so both backends see exactly the
// same modes, peaks and labels and each stage is compared on its own.
inline std::vector<Eigen::Vector3f> ModesFrom(const std::vector<uint32_t>& counts,
                                              const SphereGrid& grid, int max_modes) {
  const uint32_t min_count = std::max<uint32_t>(20, uint32_t(Sum(counts) / 500));
  std::vector<int> order(counts.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return counts[a] > counts[b]; });
  std::vector<Eigen::Vector3f> modes;
  for (int b : order) {
    if (int(modes.size()) == max_modes || counts[b] < min_count) break;
    const Eigen::Vector3f c = SphereBinCentre(grid, b);
    bool separate = true;
    for (const auto& m : modes) separate &= m.dot(c) < std::cos(Rad(20));
    if (separate) modes.push_back(c);
  }
  return modes;
}

inline std::vector<OffsetPeak> PeaksFrom(const ModeAssignment& a,
                                         const OffsetHistogramRange& range) {
  std::vector<OffsetPeak> peaks;
  const uint32_t min_count = std::max<uint32_t>(10, uint32_t(Sum(a.offset_counts) / 2000));
  const int modes = int(a.offset_counts.size() / size_t(range.bins));
  for (int m = 0; m < modes; ++m) {
    const uint32_t* h = a.offset_counts.data() + size_t(m) * range.bins;
    for (int b = 1; b + 1 < range.bins; ++b) {
      if (h[b] >= min_count && h[b] >= h[b - 1] && h[b] > h[b + 1]) {
        peaks.push_back({m + 1, range.lowest_m + (b + 0.5f) * range.bin_m});
      }
    }
  }
  return peaks;
}

// Votes in another bin (half the L1 distance of two histograms with the same total); prints
// the first differing bins as (row, column) of a `cols`-wide histogram.
inline uint64_t MovedVotes(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b, int cols,
                           const std::string& what) {
  uint64_t l1 = 0;
  int shown = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i] == b[i]) continue;
    l1 += a[i] > b[i] ? a[i] - b[i] : b[i] - a[i];
    if (shown++ < 4) {
      std::cout << "[parity] " << what << ": bin (row " << i / cols << ", col " << i % cols
                << ") cpu " << a[i] << " vulkan " << b[i] << "\n";
    }
  }
  return l1 / 2;
}

template <typename T>
size_t Mismatches(const Image<T>& a, const Image<T>& b, const std::string& what) {
  size_t count = 0;
  for (size_t i = 0; i < a.data.size(); ++i) {
    if (a.data[i] == b.data[i]) continue;
    if (count++ < 3) {
      std::cout << "[parity] " << what << ": first mismatches at (u=" << i % a.width
                << ", v=" << i / a.width << "): cpu " << int(a.data[i]) << " vulkan "
                << int(b.data[i]) << "\n";
    }
  }
  return count;
}

class PlaneStagesParityTest : public ParityTest {
 protected:
  // A bundled frame's normal map at pyramid `level` and its offset classes (stages 1-3 on the
  // CPU), as the plane pipeline clusters.
  struct LevelClasses {
    NormalMap map;
    Image<uint16_t> classes;
  };
  LevelClasses ClassesAtLevel(const std::string& path, int level) {
    const SphereGrid grid;
    const OffsetHistogramRange range;
    const DepthImageU16 raw = ReadDepthPng(path);
    DepthImageF32 depth_m(raw.width, raw.height, 0.f);
    for (size_t i = 0; i < raw.data.size(); ++i) depth_m.data[i] = raw.data[i] / 5000.f;
    const std::vector<DepthImageF32> pyramid = BuildDepthPyramid(cpu(), depth_m, {3, 0.05f});
    LevelClasses out;
    out.map = ComputeNormals(cpu(), pyramid[size_t(level)], kK.AtLevel(level), Covariance5());
    std::vector<Eigen::Vector3f> modes = ModesFrom(VoteNormalSphere(cpu(), out.map, grid), grid, 8);
    EXPECT_FALSE(modes.empty()) << path;
    if (modes.empty()) modes.push_back(Eigen::Vector3f(0, 0, -1));
    const ModeAssignment a = AssignNormalModes(cpu(), out.map, modes, Rad(15), range);
    out.classes =
        AssignOffsetClasses(cpu(), out.map, a.mode, modes, PeaksFrom(a, range), DepthTolerance{});
    return out;
  }

  // All four stages on `map`, CPU vs Vulkan, each from the same (CPU-derived) inputs.
  void CompareStages(const NormalMap& map, const std::string& what) {
    const SphereGrid grid;
    const OffsetHistogramRange range;
    const DepthTolerance tol;
    const size_t pixels = map.valid.size();
    const uint64_t valid = std::count(map.valid.begin(), map.valid.end(), 1);

    const std::vector<uint32_t> sphere_cpu = VoteNormalSphere(cpu(), map, grid);
    const std::vector<uint32_t> sphere_gpu = VoteNormalSphere(gpu(), map, grid);
    EXPECT_EQ(Sum(sphere_cpu), valid) << what;
    EXPECT_EQ(Sum(sphere_gpu), valid) << what;
    const uint64_t sphere_moved = MovedVotes(sphere_cpu, sphere_gpu, grid.cols, what + " sphere");
    EXPECT_LE(double(sphere_moved), kHistogramMovedFraction * double(valid)) << what;

    std::vector<Eigen::Vector3f> modes = ModesFrom(sphere_cpu, grid, 8);
    if (modes.empty()) modes.push_back(Eigen::Vector3f(0, 0, -1));
    const ModeAssignment modes_cpu = AssignNormalModes(cpu(), map, modes, Rad(15), range);
    const ModeAssignment modes_gpu = AssignNormalModes(gpu(), map, modes, Rad(15), range);
    const size_t mode_mismatch = Mismatches(modes_cpu.mode, modes_gpu.mode, what + " modes");
    const uint64_t assigned = Sum(modes_cpu.offset_counts);
    const uint64_t assigned_gpu =
        pixels - std::count(modes_gpu.mode.data.begin(), modes_gpu.mode.data.end(), 0);
    EXPECT_EQ(Sum(modes_gpu.offset_counts), assigned_gpu)
        << what << ": one vote per assigned pixel";
    const uint64_t offset_moved =
        MovedVotes(modes_cpu.offset_counts, modes_gpu.offset_counts, range.bins, what + " offsets");
    EXPECT_LE(double(mode_mismatch), kLabelMismatchFraction * double(pixels)) << what;
    EXPECT_LE(double(offset_moved),
              kHistogramMovedFraction * double(std::max<uint64_t>(assigned, 1)))
        << what;

    // Depth sums (whole cm per pixel): equal up to pixels that moved or rounded z * 100 + 0.5
    // across an integer (at most 1 cm each).
    const double cm_cpu = double(Sum(modes_cpu.offset_depth_cm));
    const double cm_gpu = double(Sum(modes_gpu.offset_depth_cm));
    EXPECT_LE(std::abs(cm_cpu - cm_gpu), 1e-4 * std::max(cm_cpu, 1.0)) << what << ": depth sums";

    const std::vector<OffsetPeak> peaks = PeaksFrom(modes_cpu, range);
    const Image<uint16_t> classes_cpu =
        AssignOffsetClasses(cpu(), map, modes_cpu.mode, modes, peaks, tol);
    const Image<uint16_t> classes_gpu =
        AssignOffsetClasses(gpu(), map, modes_cpu.mode, modes, peaks, tol);
    const size_t class_mismatch = Mismatches(classes_cpu, classes_gpu, what + " classes");
    EXPECT_LE(double(class_mismatch), kLabelMismatchFraction * double(pixels)) << what;

    // Components of the same classes: integers, equal element by element.
    const ComponentLabels components_cpu = LabelConnectedComponents(cpu(), classes_cpu);
    const ComponentLabels components_gpu = LabelConnectedComponents(gpu(), classes_cpu);
    EXPECT_EQ(components_gpu.count, components_cpu.count) << what;
    const size_t component_mismatch =
        Mismatches(components_cpu.labels, components_gpu.labels, what + " components");
    EXPECT_EQ(component_mismatch, 0u) << what;

    // One plane per peak (the mode's normal and the peak's offset); the classes are its labels.
    std::vector<Eigen::Vector4f> planes;
    for (const OffsetPeak& p : peaks) {
      const Eigen::Vector3f& n = modes[p.mode - 1];
      planes.emplace_back(n.x(), n.y(), n.z(), p.offset_m);
    }
    const Image<uint16_t> re_cpu =
        ReassignToPlanes(cpu(), map, classes_cpu, planes, tol, Rad(20), 2);
    const Image<uint16_t> re_gpu =
        ReassignToPlanes(gpu(), map, classes_cpu, planes, tol, Rad(20), 2);
    const size_t re_mismatch = Mismatches(re_cpu, re_gpu, what + " reassign");
    EXPECT_LE(double(re_mismatch), kLabelMismatchFraction * double(pixels)) << what;

    const auto nonzero = [](const Image<uint16_t>& im) {
      return im.data.size() - std::count(im.data.begin(), im.data.end(), 0);
    };
    std::cout << "[parity] " << what << ": " << pixels << " px, " << valid << " normals, "
              << modes.size() << " modes, " << peaks.size() << " peaks, " << nonzero(classes_cpu)
              << " classed, " << nonzero(re_cpu) << " reassigned | sphere votes moved "
              << sphere_moved << ", mode mismatches " << mode_mismatch << ", offset votes moved "
              << offset_moved << ", class mismatches " << class_mismatch
              << ", component mismatches " << component_mismatch << ", reassign mismatches "
              << re_mismatch << "\n";
  }
};

}  // namespace vkslam::testing
