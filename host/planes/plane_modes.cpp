// Plane extraction's searches on the histograms (plane_extraction.h, steps 2 and 4): the modes of
// the normals on the sphere by mean-shift, and the peaks of a mode's offset histogram.
#include "vkslam/kernels/core/cpu_clones_internal.h"
#include "vkslam/host/planes/plane_extraction.h"

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include <omp.h>

#include "vkslam/engine/error.h"
#include "vkslam/host/planes/plane_fitting_internal.h"

namespace vkslam {
namespace {

using internal::kDegToRad;

// A non-empty bin of the sphere histogram: its centre and vote count.
struct SphereBinVotes {
  Eigen::Vector3d centre;
  double weight;
};

// The bins near a climb's anchor, as float arrays (structure of arrays) padded with empty bins
// (weight 0, centre 0) to a multiple of kMeanShiftLanes, so one step's sums vectorize.
constexpr int kMeanShiftLanes = 8;
struct NearBins {
  std::vector<float> x, y, z, weight;
  void clear() { x.clear(), y.clear(), z.clear(), weight.clear(); }
  void push(const Eigen::Vector3d& c, double w) {
    x.push_back(float(c.x())), y.push_back(float(c.y())), z.push_back(float(c.z()));
    weight.push_back(float(w));
  }
  void pad() {
    while (x.size() % kMeanShiftLanes != 0) push(Eigen::Vector3d::Zero(), 0.0);
  }
};

// One mean-shift step's sums over the bins near m: k = weight exp(kappa (m . b - 1)) from the
// table (kernel[j] at 1 - c = j step, linear in between, 0 from j = steps + 1 on: the window's
// edge, without a branch), summed as (sum of k b, sum of k). In float, kMeanShiftLanes
// partial sums (bin i in lane i % lanes) added in double in lane order, so the result does not
// depend on the thread count. 1 - m . b is taken as |m - b|^2 / 2 (equal for unit
// vectors), which has no cancellation near the mode: float then keeps the kernel to ~1e-5
// relative, far below what moves a mode (the bins are 2 degrees wide). The climbs evaluate it
// ~4e5 times a frame; float and the branch-free loop let it run 8 bins at a time.
// Compiled for AVX-512, AVX2 and baseline x86-64 (FMA where there is one), picked at load time.
VKSLAM_CPU_CLONES
Eigen::Vector4d MeanShiftSums(const NearBins& near, const Eigen::Vector3d& m,
                              const std::vector<float>& kernel, float per_step, int steps) {
  constexpr int L = kMeanShiftLanes;
  float sx[L] = {}, sy[L] = {}, sz[L] = {}, sd[L] = {};
  const float mx = float(m.x()), my = float(m.y()), mz = float(m.z());
  const float top = float(steps + 1);
  const float* kt = kernel.data();
  const size_t n = near.x.size();  // a multiple of L (NearBins::pad)
  for (size_t i = 0; i < n; i += L) {
    for (int l = 0; l < L; ++l) {
      const float bx = near.x[i + l], by = near.y[i + l], bz = near.z[i + l];
      const float dx = mx - bx, dy = my - by, dz = mz - bz;
      const float q = 0.5f * (dx * dx + dy * dy + dz * dz);
      const float t = std::min(q * per_step, top);
      const int j = int(t);
      const float f = t - float(j);
      const float k0 = kt[j], k1 = kt[j + 1];
      const float k = near.weight[i + l] * (k0 + f * (k1 - k0));
      sx[l] += k * bx, sy[l] += k * by, sz[l] += k * bz, sd[l] += k;
    }
  }
  Eigen::Vector4d sums = Eigen::Vector4d::Zero();
  for (int l = 0; l < L; ++l) sums += Eigen::Vector4d(sx[l], sy[l], sz[l], sd[l]);
  return sums;
}

// Every bin's centre (SphereBinCentre, in double), computed once per thread and grid size:
// each frame needs those of all its non-empty bins.
const std::vector<Eigen::Vector3d>& SphereBinCentres(const SphereGrid& grid) {
  thread_local int rows = 0, cols = 0;
  thread_local std::vector<Eigen::Vector3d> centres;
  if (rows != grid.rows || cols != grid.cols) {
    centres.resize(size_t(grid.bins()));
    for (int b = 0; b < grid.bins(); ++b) {
      centres[size_t(b)] = SphereBinCentre(grid, b).cast<double>();
    }
    rows = grid.rows, cols = grid.cols;
  }
  return centres;
}

}  // namespace

std::vector<Eigen::Vector3f> FindSphereModes(const std::vector<uint32_t>& counts,
                                             const SphereGrid& grid, float kappa,
                                             float merge_angle_rad, int64_t min_support,
                                             float support_angle_rad, int threads) {
  if (counts.size() != size_t(grid.bins())) {
    ThrowInvalidArgument("FindSphereModes: " + std::to_string(counts.size()) +
                         " counts for a grid of " + std::to_string(grid.bins()) + " bins");
  }
  using Bin = SphereBinVotes;
  const std::vector<Eigen::Vector3d>& centres = SphereBinCentres(grid);
  std::vector<Bin> bins;
  bins.reserve(
      size_t(std::count_if(counts.begin(), counts.end(), [](uint32_t c) { return c > 0; })));
  // Seeds are the local maxima of the histogram smoothed over 3x3 bins (azimuth wraps around):
  // the raw counts have many single-bin maxima in the noise around every mode.
  const int rows = grid.rows, cols = grid.cols;
  // Column c's neighbours around the azimuth (c - 1 and c + 1, wrapping).
  auto left = [&](int c) { return c == 0 ? cols - 1 : c - 1; };
  auto right = [&](int c) { return c == cols - 1 ? 0 : c + 1; };
  auto bin_at = [&](int r, int c) { return r * cols + c; };
  // The 3x3 sums, separably: along each row (wrapping), then over the (clipped) rows.
  std::vector<uint32_t> across(counts.size()), smooth(counts.size(), 0u);
  for (int r = 0; r < rows; ++r) {
    const uint32_t* row = counts.data() + size_t(r) * size_t(cols);
    for (int c = 0; c < cols; ++c) {
      across[size_t(bin_at(r, c))] = row[left(c)] + row[c] + row[right(c)];
    }
  }
  for (int r = 0; r < rows; ++r) {
    for (int dr = -1; dr <= 1; ++dr) {
      if (r + dr < 0 || r + dr >= rows) continue;
      const uint32_t* from = across.data() + size_t(r + dr) * size_t(cols);
      uint32_t* to = smooth.data() + size_t(r) * size_t(cols);
      for (int c = 0; c < cols; ++c) to[c] += from[c];
    }
  }
  std::vector<int> seeds;
  // bins holds the non-empty bins in index order, so row by row: row_begin[r] is where row r
  // starts, and a query within some angle of a direction scans only the rows it can reach.
  std::vector<size_t> row_begin(size_t(rows) + 1, 0);
  for (int b = 0; b < grid.bins(); ++b) {
    if (counts[b] == 0) continue;
    row_begin[size_t(b / cols) + 1] = bins.size() + 1;
    bins.push_back({centres[size_t(b)], double(counts[b])});
    // Equal smoothed values are broken by the raw count, then by bin index, so a plateau gives
    // one seed (a lone bin's neighbours all share its smoothed value).
    const int row = b / cols, col = b % cols;
    auto above = [&](int nb) {
      if (smooth[nb] != smooth[b]) return smooth[nb] > smooth[b];
      if (counts[nb] != counts[b]) return counts[nb] > counts[b];
      return nb < b;
    };
    bool is_max = true;
    for (int dr = -1; dr <= 1 && is_max; ++dr) {
      for (int dc = -1; dc <= 1 && is_max; ++dc) {
        const int r = row + dr;
        if ((dr == 0 && dc == 0) || r < 0 || r >= rows) continue;
        const int nb = bin_at(r, dc < 0 ? left(col) : dc > 0 ? right(col) : col);
        if (nb != b && above(nb)) is_max = false;
      }
    }
    if (is_max) seeds.push_back(b);
  }
  for (int r = 1; r <= rows; ++r)
    row_begin[size_t(r)] = std::max(row_begin[size_t(r)], row_begin[size_t(r) - 1]);
  // The bins whose centres can lie within angle acos(cos_min) of unit vector a: a bin centre's
  // pole coordinate t is its row's centre, and t of a point within angle alpha of a lies within
  // [cos(theta_a + alpha), cos(theta_a - alpha)] (theta: polar angle). One row of slack on each
  // side absorbs rounding; the callers test every returned bin exactly.
  const Eigen::Vector3d pole = SphereGridPole().cast<double>();
  auto rows_near = [&](const Eigen::Vector3d& a, double cos_min) {
    const double theta = std::acos(std::clamp(a.dot(pole), -1.0, 1.0));
    const double alpha = std::acos(std::clamp(cos_min, -1.0, 1.0));
    const double t_lo = std::cos(std::min(M_PI, theta + alpha));
    const double t_hi = std::cos(std::max(0.0, theta - alpha));
    const int r_lo = std::max(0, int(std::floor((t_lo + 1.0) * 0.5 * rows - 0.5)) - 1);
    const int r_hi = std::min(rows - 1, int(std::ceil((t_hi + 1.0) * 0.5 * rows - 0.5)) + 1);
    return std::pair<size_t, size_t>(row_begin[size_t(r_lo)], row_begin[size_t(r_hi) + 1]);
  };
  std::sort(seeds.begin(), seeds.end(), [&](int a, int b) {
    return smooth[a] != smooth[b] ? smooth[a] > smooth[b] : a < b;
  });
  // A mode with min_support pixels within support_angle has a densest 3x3 block (a seed) of at
  // least min_support x (9 bins' area / the cap's area): weaker seeds cannot grow one.
  const double cap_sr = 2.0 * M_PI * (1.0 - std::cos(double(support_angle_rad)));
  const double min_seed =
      double(min_support) * 9.0 * (4.0 * M_PI / grid.bins()) / std::max(cap_sr, 1e-12);
  seeds.erase(
      std::find_if(seeds.begin(), seeds.end(), [&](int b) { return double(smooth[b]) < min_seed; }),
      seeds.end());
  if (seeds.size() > 256) seeds.resize(256);

  // Mean-shift with the vMF kernel over the bins within a window around the current mode.
  const double sigma = 1.0 / std::sqrt(double(kappa));
  const double window =
      std::min(M_PI, std::max(4.0 * sigma, 3.0 * std::sqrt(4.0 * M_PI / grid.bins())));
  const double margin = 4.0 * kDegToRad;
  // The kernel exp(kappa (c - 1)) tabulated over the window's range of 1 - c and interpolated
  // linearly (relative error below 1e-5 at kappa 300): the climbs evaluate it ~1e5 times.
  const double c_window = std::cos(window);
  constexpr int kKernelSteps = 1024;
  const double kernel_step = std::max(1.0 - c_window, 1e-12) / kKernelSteps;
  // Past the window (j > kKernelSteps) the kernel is 0: the last step ramps down to it, and
  // bins farther out (their index clamped to kKernelSteps + 1) add nothing.
  std::vector<float> kernel(kKernelSteps + 3, 0.f);
  for (int j = 0; j <= kKernelSteps; ++j)
    kernel[size_t(j)] = float(std::exp(-double(kappa) * j * kernel_step));
  const float per_step = float(1.0 / kernel_step);
  const double cos_margin = std::cos(margin);
  const double cos_converged = std::cos(1e-5);
  struct Mode {
    Eigen::Vector3d direction;
    double density;
  };
  // Every seed climbs on its own (in parallel: the climbs share nothing); then, in seed order
  // (strongest first), a climb that ended within the merge angle of an earlier one is its
  // duplicate. The result does not depend on the thread count.
  struct Climb {
    Eigen::Vector3d direction = Eigen::Vector3d::Zero();
    double density = 0.0;
    bool done = false;  // false: the seed lies in sparse territory (see below)
  };
  std::vector<Climb> climbs(seeds.size());
#pragma omp parallel num_threads(std::max(1, threads))
  {
    NearBins near;  // the bins within window + margin of the climb's anchor
#pragma omp for schedule(dynamic, 1)
    for (int s = 0; s < int(seeds.size()); ++s) {
      Eigen::Vector3d m = centres[size_t(seeds[size_t(s)])];
      Eigen::Vector3d anchor = m;
      // Gathers the bins near the anchor and returns the support (votes within
      // support_angle) there.
      auto collect = [&] {
        near.clear();
        const double c = std::cos(std::min(M_PI, window + margin));
        const double c_support = std::cos(double(support_angle_rad));
        double support = 0.0;
        const auto [first, last] = rows_near(anchor, std::min(c, c_support));
        for (size_t i = first; i < last; ++i) {
          const Bin& b = bins[i];
          const double d = b.centre.dot(anchor);
          if (d >= c) near.push(b.centre, b.weight);
          if (d >= c_support) support += b.weight;
        }
        near.pad();
        return support;
      };
      // A seed without min_support votes around it lies in sparse territory: the mode it
      // could climb to has a denser seed of its own.
      if (collect() < double(min_support)) continue;
      double density = 0.0;
      for (int it = 0; it < 50; ++it) {
        if (m.dot(anchor) < cos_margin) {  // moved more than margin
          anchor = m;
          collect();
        }
        const Eigen::Vector4d sums = MeanShiftSums(near, m, kernel, per_step, kKernelSteps);
        const Eigen::Vector3d sum = sums.head<3>();
        density = sums.w();
        if (!(sum.norm() > 0.0)) break;
        const Eigen::Vector3d next = sum.normalized();
        // Converged when the step is below 1e-5 rad: next . m > cos(1e-5), the test that
        // acos(clamp(next . m)) < 1e-5 makes, without the acos. (The seed m is a float bin
        // centre whose norm may exceed 1 by ~1e-7, so a first step below ~4e-4 rad also
        // counts as converged, as it always has.)
        const bool converged = next.dot(m) > cos_converged;
        m = next;
        if (converged) break;
      }
      climbs[size_t(s)] = {m, density, true};
    }
  }
  std::vector<Mode> converged;
  const double cos_capture = merge_angle_rad > 0.f ? std::cos(double(merge_angle_rad)) : 2.0;
  for (const Climb& c : climbs) {
    if (!c.done) continue;
    bool duplicate = false;
    for (const Mode& earlier : converged)
      duplicate |= earlier.direction.dot(c.direction) >= cos_capture;
    if (!duplicate) converged.push_back({c.direction, c.density});
  }
  std::stable_sort(converged.begin(), converged.end(),
                   [](const Mode& a, const Mode& b) { return a.density > b.density; });
  std::vector<Eigen::Vector3f> modes;
  const double cos_merge = std::cos(double(merge_angle_rad));
  const double cos_support = std::cos(double(support_angle_rad));
  for (const Mode& c : converged) {
    bool duplicate = false;
    for (const Eigen::Vector3f& m : modes)
      duplicate |= m.cast<double>().dot(c.direction) >= cos_merge;
    if (duplicate) continue;
    double support = 0.0;
    const auto [first, last] = rows_near(c.direction, cos_support);
    for (size_t i = first; i < last; ++i) {
      if (bins[i].centre.dot(c.direction) >= cos_support) support += bins[i].weight;
    }
    if (support < double(min_support)) continue;
    modes.push_back(c.direction.normalized().cast<float>());
    if (modes.size() == size_t(kMaxPlaneModes)) break;
  }
  return modes;
}

std::vector<float> FindOffsetPeaks(const uint32_t* counts, const uint32_t* depth_cm,
                                   const OffsetHistogramRange& range,
                                   const DepthTolerance& tolerance, int64_t min_support) {
  std::vector<int> order;
  for (int j = 0; j < range.bins; ++j) {
    if (counts[j] > 0) order.push_back(j);
  }
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return counts[a] > counts[b]; });
  auto centre = [&](int j) { return double(range.lowest_m) + (j + 0.5) * double(range.bin_m); };
  // Bins already inside some candidate's window: a later (smaller) bin there is its flank.
  std::vector<uint8_t> claimed(size_t(range.bins), 0);
  std::vector<float> peaks;
  for (int j : order) {
    if (claimed[size_t(j)]) continue;
    // Two planes closer than twice the noise of their pixels cannot be told apart by offset.
    const float z = 0.01f * float(depth_cm[j]) / float(counts[j]);
    const double sep = std::max(2.0 * tolerance.AtDepth(z), 3.0 * range.bin_m);
    const int half = int(std::ceil(sep / range.bin_m));
    const int lo = std::max(0, j - half), hi = std::min(range.bins - 1, j + half);
    double support = 0.0, weighted = 0.0;
    const int core = std::max(1, half / 2);
    for (int k = std::max(0, j - core); k <= std::min(range.bins - 1, j + core); ++k) {
      support += counts[k];
      weighted += counts[k] * centre(k);
    }
    for (int k = lo; k <= hi; ++k) claimed[size_t(k)] = 1;
    if (support >= double(min_support)) peaks.push_back(float(weighted / support));
  }
  return peaks;
}

}  // namespace vkslam
