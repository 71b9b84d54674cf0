// The plane-extraction pipeline of plane_extraction.h: kernels/image/planes.h stages for the pixel
// work, and here the small host steps between them (mode and peak search, plane fits, merging).
#include "vkslam/kernels/core/cpu_clones_internal.h"
#include "vkslam/host/planes/plane_extraction.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <numeric>
#include <sstream>

#include <omp.h>

#include <Eigen/Eigenvalues>

#include "vkslam/engine/error.h"
#include "vkslam/kernels/image/pyramid.h"

namespace vkslam {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
// Step 7 picks each full-resolution pixel's plane among those of the 3x3 coarse cells around it.
constexpr int kRefineRadius = 1;

void CheckOptions(const PlaneExtractionOptions& o) {
  std::ostringstream s;
  auto angle = [&](float deg, const char* name, bool zero_ok) {
    if (!(deg <= 90.f && (zero_ok ? deg >= 0.f : deg > 0.f))) {
      s << "PlaneExtractionOptions::" << name << " = " << deg << " must be in "
        << (zero_ok ? "[0, 90]" : "(0, 90]") << " degrees; ";
    }
  };
  angle(o.mode_angle_deg, "mode_angle_deg", false);
  angle(o.mode_merge_angle_deg, "mode_merge_angle_deg", true);
  angle(o.reassign_angle_deg, "reassign_angle_deg", false);
  angle(o.merge_angle_deg, "merge_angle_deg", true);
  angle(o.normal_agreement_deg, "normal_agreement_deg", false);
  angle(o.edge_angle_deg, "edge_angle_deg", false);
  if (!(o.edge_min_curvature >= 0.f) || std::isnan(o.edge_min_curvature)) {
    s << "PlaneExtractionOptions::edge_min_curvature = " << o.edge_min_curvature << " must be >= 0; ";
  }
  if (!(o.kappa >= 1.f && o.kappa <= 1e6f)) {
    s << "PlaneExtractionOptions::kappa = " << o.kappa << " must be in [1, 1e6]; ";
  }
  if (o.reassign_radius < 0 || o.reassign_radius > 8) {
    s << "PlaneExtractionOptions::reassign_radius = " << o.reassign_radius << " must be in [0, 8]; ";
  }
  if (o.reassign_passes < 0 || o.reassign_passes > 16) {
    s << "PlaneExtractionOptions::reassign_passes = " << o.reassign_passes << " must be in [0, 16]; ";
  }
  for (const auto& [t, name] : {std::pair<const DepthTolerance&, const char*>{o.tolerance, "tolerance"},
                                 {o.membership, "membership"}}) {
    if (!(std::isfinite(t.a) && std::isfinite(t.b) && std::isfinite(t.c) && std::isfinite(t.k_sigma) &&
          std::isfinite(t.min_m))) {
      s << "PlaneExtractionOptions::" << name << " (DepthTolerance) has a non-finite value; ";
    } else if (t.a < 0 || t.b < 0 || t.k_sigma < 0 || !(t.min_m > 0)) {
      s << "PlaneExtractionOptions::" << name << ": a=" << t.a << ", b=" << t.b << ", k_sigma="
        << t.k_sigma << " must be >= 0 and min_m=" << t.min_m << " > 0; ";
    }
  }
  if (o.cluster_level < 0 || o.cluster_level > 4) {
    s << "PlaneExtractionOptions::cluster_level = " << o.cluster_level << " must be in [0, 4]; ";
  }
  if (!(o.merge_tolerance_fraction >= 0.f) || !std::isfinite(o.merge_tolerance_fraction)) {
    s << "PlaneExtractionOptions::merge_tolerance_fraction = " << o.merge_tolerance_fraction
      << " must be finite and >= 0; ";
  }
  if (!(o.absorb_distance_m >= 0.0) || !std::isfinite(o.absorb_distance_m) ||
      !(o.absorb_max_fraction >= 0.0 && o.absorb_max_fraction <= 1.0)) {
    s << "PlaneExtractionOptions::absorb_distance_m = " << o.absorb_distance_m
      << " must be finite and >= 0 and absorb_max_fraction = " << o.absorb_max_fraction
      << " in [0, 1]; ";
  }
  if (o.min_plane_pixels < 3) {
    s << "PlaneExtractionOptions::min_plane_pixels = " << o.min_plane_pixels << " must be >= 3; ";
  }
  if (!(o.min_plane_area_m2 >= 0.0) || !std::isfinite(o.min_plane_area_m2)) {
    s << "PlaneExtractionOptions::min_plane_area_m2 = " << o.min_plane_area_m2
      << " must be finite and >= 0; ";
  }
  if (!s.str().empty()) ThrowInvalidArgument(s.str());
}

// A plane fitted to a segment's moments; count == 0 means "no plane".
struct Fit {
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  double offset = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double rms = 0.0;
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();
  int64_t count = 0;
};

Fit FitPlane(const SegmentMoments& m) {
  Fit f;
  if (m.count < 3) return f;
  const double n = double(m.count);
  f.centroid = m.sum / n;
  const Eigen::Matrix3d scatter = m.sum_outer / n - f.centroid * f.centroid.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
  const Eigen::Vector3d lambda = eigen.eigenvalues().cwiseMax(0.0);  // ascending
  const Eigen::Matrix3d e = eigen.eigenvectors();
  if (!(lambda(1) > 0.0)) return f;  // collinear or a single point: no plane
  f.normal = e.col(0);
  if (f.normal.dot(f.centroid) > 0.0) f.normal = -f.normal;  // face the camera
  f.offset = -f.normal.dot(f.centroid);
  f.rms = std::sqrt(lambda(0));
  // Residual variance per point, then the normal's covariance in the plane's tangent
  // directions (scatter eigenvalues l_j N) and the offset's through d = -n . c.
  const double sigma2 = lambda(0) * n / std::max(n - 3.0, 1.0);
  const Eigen::Matrix3d cov_n =
      sigma2 * (e.col(1) * e.col(1).transpose() / (lambda(1) * n) +
                e.col(2) * e.col(2).transpose() / (lambda(2) * n));
  f.covariance.topLeftCorner<3, 3>() = cov_n;
  const Eigen::Vector3d cov_nd = -cov_n * f.centroid;
  f.covariance.topRightCorner<3, 1>() = cov_nd;
  f.covariance.bottomLeftCorner<1, 3>() = cov_nd.transpose();
  f.covariance(3, 3) = sigma2 / n + f.centroid.dot(cov_n * f.centroid);
  f.count = m.count;
  return f;
}

std::vector<Eigen::Vector4f> PlaneVectors(const std::vector<Fit>& fits) {
  std::vector<Eigen::Vector4f> out;
  for (const Fit& f : fits) {
    out.emplace_back(float(f.normal.x()), float(f.normal.y()), float(f.normal.z()),
                     float(f.offset));
    out.back().head<3>().normalize();
  }
  return out;
}

// FitPlane of each label's moments, computed once for the same sums: the eigen-solve is the
// costly part of fitting, keeping and merging, which ask for the same fits again.
class FitCache {
 public:
  explicit FitCache(size_t labels) : fits_(labels), fitted_(labels, 0) {}
  const Fit& Of(const std::vector<SegmentMoments>& moments, size_t k) {
    if (!fitted_[k]) fits_[k] = FitPlane(moments[k]), fitted_[k] = 1;
    return fits_[k];
  }
  void Set(size_t k, const Fit& fit) { fits_[k] = fit, fitted_[k] = 1; }
  void Forget(size_t k) { fitted_[k] = 0; }

 private:
  std::vector<Fit> fits_;
  std::vector<uint8_t> fitted_;
};

// Fits every label's moments (index 0 unused; from *cache where given) and keeps those with at
// least min_count pixels and a proper plane; returns the kept fits and the map old label -> new
// label (0 = dropped), and in *kept_moments (if given) the kept labels' moments by new label.
std::vector<Fit> KeepFits(const std::vector<SegmentMoments>& moments, int64_t min_count,
                          std::vector<uint16_t>* relabel, FitCache* cache = nullptr,
                          std::vector<SegmentMoments>* kept_moments = nullptr) {
  std::vector<Fit> kept;
  relabel->assign(moments.size(), 0);
  if (kept_moments != nullptr) kept_moments->assign(1, SegmentMoments());
  for (size_t k = 1; k < moments.size(); ++k) {
    if (moments[k].count < min_count) continue;
    const Fit f = cache != nullptr ? cache->Of(moments, k) : FitPlane(moments[k]);
    if (f.count == 0 || kept.size() >= size_t(kMaxOffsetPeaks)) continue;
    kept.push_back(f);
    (*relabel)[k] = uint16_t(kept.size());
    if (kept_moments != nullptr) kept_moments->push_back(moments[k]);
  }
  return kept;
}

template <typename Label>
Image<uint16_t> Relabel(const Image<Label>& labels, const std::vector<uint16_t>& map) {
  Image<uint16_t> out(labels.width, labels.height, 0);
  for (size_t i = 0; i < labels.data.size(); ++i) out.data[i] = map[size_t(labels.data[i])];
  return out;
}

// How well plane (n, d) explains a segment: the RMS distance of its points, from the moments
// (n^T C n + (n . c + d)^2 with centroid c and scatter C, so no pixel is revisited).
double RmsToPlane(const SegmentMoments& m, const Eigen::Vector3d& n, double d) {
  const double count = double(m.count);
  const Eigen::Vector3d c = m.sum / count;
  const Eigen::Matrix3d scatter = m.sum_outer / count - c * c.transpose();
  const double along = n.dot(c) + d;
  return std::sqrt(std::max(0.0, n.dot(scatter * n) + along * along));
}

// Whether two segments are one plane: their normals within the merge angle, and the plane
// fitted to their union adds little to each part's RMS distance: sqrt(rms_union^2 -
// rms_own^2) at most merge_tolerance_fraction of the depth tolerance at the part's centroid.
// Parallel surfaces farther apart than about that tolerance, steps and bends stay apart; the
// test does not loosen for parts that are rough (or hold absorbed things), as a ratio would.
// fa and fb are FitPlane(a) and FitPlane(b), which the caller keeps between tests.
// On true, *union_fit is FitPlane of the union (a + b).
bool OnePlane(const SegmentMoments& a, const Fit& fa, const SegmentMoments& b, const Fit& fb,
              const PlaneExtractionOptions& o, Fit* union_fit) {
  if (fa.count == 0 || fb.count == 0) return false;
  if (fa.normal.dot(fb.normal) < std::cos(o.merge_angle_deg * kDegToRad)) return false;
  SegmentMoments both = a;
  both.Add(b);
  const Fit fu = FitPlane(both);
  if (fu.count == 0) return false;
  *union_fit = fu;
  for (const Fit* part : {&fa, &fb}) {
    const SegmentMoments& m = part == &fa ? a : b;
    const double rms = RmsToPlane(m, fu.normal, fu.offset);
    const double extra = std::sqrt(std::max(0.0, rms * rms - part->rms * part->rms));
    const double limit =
        o.merge_tolerance_fraction * o.tolerance.AtDepth(float(part->centroid.z()));
    if (extra > limit) return false;
  }
  return true;
}

// Whether `small` lies on `large`: at most absorb_max_fraction of its pixels, its normal within
// the merge angle and its points within absorb_distance_m of the large plane (RMS): papers,
// mats and other thin things lying on a desk or floor, which would otherwise split it.
bool LiesOn(const SegmentMoments& small, const Fit& fs, const SegmentMoments& large, const Fit& fl,
            const PlaneExtractionOptions& o) {
  if (o.absorb_distance_m <= 0.0 || double(small.count) > o.absorb_max_fraction * double(large.count)) {
    return false;
  }
  if (fs.count == 0 || fl.count == 0) return false;
  if (fs.normal.dot(fl.normal) < std::cos(o.merge_angle_deg * kDegToRad)) return false;
  return RmsToPlane(small, fl.normal, fl.offset) <= o.absorb_distance_m;
}

// Merges touching segments that are one plane (OnePlane) and, if `absorb`, thin segments that
// lie on a larger one (LiesOn). Segments touch where a row or
// column steps from one label to another across at most `gap` unlabelled pixels. Pairs are
// tried in decreasing order of contact (then by label), each against the unions formed so far,
// so the result is deterministic. On return *moments holds each union's sums at its smallest
// label (and nothing at the others), and *fits their fits where known; returns old label ->
// that label.
std::vector<uint16_t> MergePlanes(const Image<uint16_t>& labels, int gap, bool absorb,
                                  const PlaneExtractionOptions& o, int threads,
                                  std::vector<SegmentMoments>* moments, FitCache* fits) {
  const int w = labels.width, h = labels.height;
  // Contacts between labels a < b, one per touching pixel pair, counted per row band by each
  // thread: in a dense per-thread a x b table where the labels are few (the usual case: a sort
  // of the ~1e4 contacts of a VGA frame would cost more than finding them), else as a list of
  // (a << 16 | b) that is sorted. Either gives the same counts.
  const size_t labels_n = moments->size();
  const bool dense = labels_n <= 256;
  std::vector<std::vector<uint32_t>> per_thread(size_t(std::max(threads, 1)));
#pragma omp parallel num_threads(threads)
  {
    std::vector<uint32_t>& mine = per_thread[size_t(omp_get_thread_num())];
    mine.assign(dense ? labels_n * labels_n : 0, 0u);
    auto touch = [&](uint16_t a, uint16_t b) {
      if (a == b) return;
      const uint16_t lo = std::min(a, b), hi = std::max(a, b);
      if (dense) {
        ++mine[size_t(lo) * labels_n + hi];
      } else {
        mine.push_back(uint32_t(lo) << 16 | hi);
      }
    };
    // Pixels whose right and lower neighbours both carry their own label touch nothing new:
    // a vectorised pass over the row marks the others (most pixels are inside a segment).
    std::vector<uint8_t> busy(size_t(w) + 8, 0);
#pragma omp for schedule(static)
    for (int v = 0; v < h; ++v) {
      const uint16_t* row = labels.data.data() + size_t(v) * size_t(w);
      const uint16_t* below = v + 1 < h ? row + w : row;
      for (int u = 0; u + 1 < w; ++u) {
        busy[size_t(u)] = (row[u] != 0) & ((row[u + 1] != row[u]) | (below[u] != row[u]));
      }
      busy[size_t(w) - 1] = row[w - 1] != 0;
      for (int u = 0; u < w; ++u) {
        if (!busy[size_t(u)]) {
          uint64_t eight;  // skip runs of quiet pixels 8 at a time
          std::memcpy(&eight, busy.data() + u, sizeof(eight));
          if (eight == 0 && u + 8 <= w) u += 7;
          continue;
        }
        const uint16_t a = row[u];
        for (int k = 1; k <= gap + 1 && u + k < w; ++k) {  // the next label along the row
          if (row[u + k] != 0) {
            touch(a, row[u + k]);
            break;
          }
        }
        for (int k = 1; k <= gap + 1 && v + k < h; ++k) {  // and down the column
          const uint16_t b = labels.data[size_t(v + k) * size_t(w) + size_t(u)];
          if (b != 0) {
            touch(a, b);
            break;
          }
        }
      }
    }
  }
  std::vector<std::pair<int64_t, uint32_t>> pairs;  // (-contacts, a << 16 | b)
  if (dense) {
    for (size_t a = 1; a < labels_n; ++a) {
      for (size_t b = a + 1; b < labels_n; ++b) {
        int64_t count = 0;
        for (const auto& mine : per_thread) count += mine.empty() ? 0 : mine[a * labels_n + b];
        if (count > 0) pairs.emplace_back(-count, uint32_t(a) << 16 | uint32_t(b));
      }
    }
  } else {
    std::vector<uint32_t> contacts;
    for (const auto& mine : per_thread) contacts.insert(contacts.end(), mine.begin(), mine.end());
    std::sort(contacts.begin(), contacts.end());
    for (size_t i = 0; i < contacts.size();) {
      size_t j = i;
      while (j < contacts.size() && contacts[j] == contacts[i]) ++j;
      pairs.emplace_back(-int64_t(j - i), contacts[i]);
      i = j;
    }
  }
  std::sort(pairs.begin(), pairs.end());
  std::vector<uint16_t> parent(moments->size());
  std::iota(parent.begin(), parent.end(), uint16_t(0));
  auto find = [&](uint16_t i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  // Each root's fit, computed when first needed; a union's is the one its test computed (the
  // sums a + b and b + a are the same bits).
  auto fit_of = [&](uint16_t r) -> const Fit& { return fits->Of(*moments, r); };
  // Two sweeps: a union formed late in the first can still meet its other neighbours. A pair
  // whose two roots are unchanged since it was refused is refused again without a test.
  std::vector<uint32_t> version(moments->size(), 0);
  std::vector<std::array<uint32_t, 4>> refused(pairs.size(), {0, 0, 0, 0});  // roots, versions
  std::vector<uint8_t> was_refused(pairs.size(), 0);
  for (int sweep = 0; sweep < 2; ++sweep) {
    for (size_t p = 0; p < pairs.size(); ++p) {
      const uint32_t pair = pairs[p].second;
      const uint16_t ra = find(uint16_t(pair >> 16)), rb = find(uint16_t(pair & 0xffffu));
      if (ra == rb) continue;
      const std::array<uint32_t, 4> state = {ra, rb, version[ra], version[rb]};
      if (was_refused[p] && refused[p] == state) continue;
      const SegmentMoments& a = (*moments)[ra];
      const SegmentMoments& b = (*moments)[rb];
      const Fit& fa = fit_of(ra);
      const Fit& fb = fit_of(rb);
      Fit union_fit;
      const bool one = OnePlane(a, fa, b, fb, o, &union_fit);
      if (!one && !(absorb && (LiesOn(a, fa, b, fb, o) || LiesOn(b, fb, a, fa, o)))) {
        was_refused[p] = 1;
        refused[p] = state;
        continue;
      }
      const uint16_t keep = std::min(ra, rb), drop = std::max(ra, rb);
      parent[drop] = keep;
      (*moments)[keep].Add((*moments)[drop]);
      (*moments)[drop] = SegmentMoments();
      fits->Forget(drop);
      if (one) {
        fits->Set(keep, union_fit);
      } else {
        fits->Forget(keep);
      }
      ++version[keep];
    }
  }
  std::vector<uint16_t> map(moments->size(), 0);
  for (size_t k = 1; k < map.size(); ++k) map[k] = find(uint16_t(k));
  return map;
}

class StageClock {
 public:
  explicit StageClock(PlaneSegmentation* out) : out_(out), start_(Now()) {}
  void Lap(const char* name) {
    const double now = Now();
    out_->stage_ms.emplace_back(name, now - start_);
    start_ = now;
  }

 private:
  static double Now() {
    return std::chrono::duration<double, std::milli>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  PlaneSegmentation* out_;
  double start_;
};

// A non-empty bin of the sphere histogram: its centre and vote count.
struct SphereBinVotes {
  Eigen::Vector3d centre;
  double weight;
};

// One mean-shift step's sums over the bins near m: for those within the window
// (m . b >= c_window), k = weight exp(kappa (m . b - 1)) from the table (kernel[j] at
// 1 - c = j step, linear in between, j at most steps), summed as (sum of k b, sum of k).
// Compiled for AVX-512, AVX2 and baseline x86-64 (FMA where there is one), picked at load time.
VKSLAM_CPU_CLONES
Eigen::Vector4d MeanShiftSums(const std::vector<SphereBinVotes>& near, const Eigen::Vector3d& m,
                              double c_window, const std::vector<double>& kernel,
                              double kernel_step, int steps) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double density = 0.0;
  const double per_step = 1.0 / kernel_step;  // a multiply in the loop, not a division
  for (const SphereBinVotes& b : near) {
    const double c = m.dot(b.centre);
    if (c < c_window) continue;
    const double x = std::max(0.0, 1.0 - c) * per_step;
    const int j = std::min(int(x), steps);
    const double f = x - j;
    const double k = b.weight * (kernel[size_t(j)] + f * (kernel[size_t(j) + 1] - kernel[size_t(j)]));
    sum += k * b.centre;
    density += k;
  }
  return Eigen::Vector4d(sum.x(), sum.y(), sum.z(), density);
}

}  // namespace

std::vector<Eigen::Vector3f> FindSphereModes(const std::vector<uint32_t>& counts,
                                             const SphereGrid& grid, float kappa,
                                             float merge_angle_rad, int64_t min_support,
                                             float support_angle_rad, int threads) {
  if (counts.size() != size_t(grid.bins())) {
    ThrowInvalidArgument("FindSphereModes: " + std::to_string(counts.size()) + " counts for a grid of " +
            std::to_string(grid.bins()) + " bins");
  }
  using Bin = SphereBinVotes;
  std::vector<Bin> bins;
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
    bins.push_back({SphereBinCentre(grid, b).cast<double>(), double(counts[b])});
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
  for (int r = 1; r <= rows; ++r) row_begin[size_t(r)] = std::max(row_begin[size_t(r)], row_begin[size_t(r) - 1]);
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
  const double min_seed = double(min_support) * 9.0 * (4.0 * M_PI / grid.bins()) / std::max(cap_sr, 1e-12);
  seeds.erase(std::find_if(seeds.begin(), seeds.end(), [&](int b) { return double(smooth[b]) < min_seed; }),
              seeds.end());
  if (seeds.size() > 256) seeds.resize(256);

  // Mean-shift with the vMF kernel over the bins within a window around the current mode.
  const double sigma = 1.0 / std::sqrt(double(kappa));
  const double window = std::min(M_PI, std::max(4.0 * sigma, 3.0 * std::sqrt(4.0 * M_PI / grid.bins())));
  const double margin = 4.0 * kDegToRad;
  // The kernel exp(kappa (c - 1)) tabulated over the window's range of 1 - c and interpolated
  // linearly (relative error below 1e-5 at kappa 300): the climbs evaluate it ~1e5 times.
  const double c_window = std::cos(window);
  constexpr int kKernelSteps = 1024;
  const double kernel_step = std::max(1.0 - c_window, 1e-12) / kKernelSteps;
  std::vector<double> kernel(kKernelSteps + 2);
  for (int j = 0; j < kKernelSteps + 2; ++j) kernel[size_t(j)] = std::exp(-double(kappa) * j * kernel_step);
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
    std::vector<Bin> near;  // the bins within window + margin of the climb's anchor
#pragma omp for schedule(dynamic, 1)
    for (int s = 0; s < int(seeds.size()); ++s) {
      Eigen::Vector3d m = SphereBinCentre(grid, seeds[size_t(s)]).cast<double>();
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
          if (d >= c) near.push_back(b);
          if (d >= c_support) support += b.weight;
        }
        return support;
      };
      // A seed without min_support votes around it lies in sparse territory: the mode it
      // could climb to has a denser seed of its own.
      if (collect() < double(min_support)) continue;
      double density = 0.0;
      for (int it = 0; it < 50; ++it) {
        if (std::acos(std::clamp(m.dot(anchor), -1.0, 1.0)) > margin) {
          anchor = m;
          collect();
        }
        const Eigen::Vector4d sums = MeanShiftSums(near, m, c_window, kernel, kernel_step, kKernelSteps);
        const Eigen::Vector3d sum = sums.head<3>();
        density = sums.w();
        if (!(sum.norm() > 0.0)) break;
        const Eigen::Vector3d next = sum.normalized();
        const double step = std::acos(std::clamp(next.dot(m), -1.0, 1.0));
        m = next;
        if (step < 1e-5) break;
      }
      climbs[size_t(s)] = {m, density, true};
    }
  }
  std::vector<Mode> converged;
  const double cos_capture = merge_angle_rad > 0.f ? std::cos(double(merge_angle_rad)) : 2.0;
  for (const Climb& c : climbs) {
    if (!c.done) continue;
    bool duplicate = false;
    for (const Mode& earlier : converged) duplicate |= earlier.direction.dot(c.direction) >= cos_capture;
    if (!duplicate) converged.push_back({c.direction, c.density});
  }
  std::stable_sort(converged.begin(), converged.end(),
                   [](const Mode& a, const Mode& b) { return a.density > b.density; });
  std::vector<Eigen::Vector3f> modes;
  const double cos_merge = std::cos(double(merge_angle_rad));
  const double cos_support = std::cos(double(support_angle_rad));
  for (const Mode& c : converged) {
    bool duplicate = false;
    for (const Eigen::Vector3f& m : modes) duplicate |= m.cast<double>().dot(c.direction) >= cos_merge;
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

namespace {

// Step 7 and the full-resolution moments, asked for once the coarse labels and their planes are
// known (so that full-resolution normals need only be computed where step 7 reads them): the
// full-resolution labels into *labels, their moments into *moments.
using RefineStep = std::function<void(const Image<uint16_t>& coarse_labels,
                                      const std::vector<Eigen::Vector4f>& planes,
                                      Image<uint16_t>* labels, std::vector<SegmentMoments>* moments)>;

// The pipeline after step 1, for a width x height frame. Steps 2-6 run on `coarse`, the points
// and normals of pyramid level `level` (16x fewer pixels at level 2, and normals averaged over a
// wider support); step 7 (`refine`) labels the full-resolution pixels from them, and the
// statistics come from the full-resolution points. With level 0, coarse is the full map.
// `assigned` is kept between frames by a PlaneExtractor.
void Extract(Context& context, int width, int height, const RefineStep& refine,
             const NormalMap& coarse, int level, const PinholeIntrinsics& intrinsics,
             const PlaneExtractionOptions& o, ModeAssignment* assigned_scratch,
             Image<uint16_t>* refined, PlaneSegmentation* result) {
  PlaneSegmentation& out = *result;
  StageClock clock(&out);
  out.labels.width = width;
  out.labels.height = height;
  out.labels.data.resize(size_t(width) * size_t(height));  // all written at the end
  // Pixel counts at the clustering level: a coarse pixel stands for 4^level full ones.
  const int64_t per_coarse = int64_t(1) << (2 * level);
  const int64_t min_coarse = std::max<int64_t>(3, o.min_plane_pixels / per_coarse);

  const std::vector<uint32_t> votes = VoteNormalSphere(context, coarse, o.grid);
  const float mode_angle = float(o.mode_angle_deg * kDegToRad);
  out.normal_modes = FindSphereModes(votes, o.grid, o.kappa, float(o.mode_merge_angle_deg * kDegToRad),
                                     min_coarse, mode_angle, context.cpu_threads());
  clock.Lap("sphere modes");
  if (out.normal_modes.empty()) {
    std::fill(out.labels.data.begin(), out.labels.data.end(), uint16_t(0));
    return;
  }

  AssignNormalModes(context, coarse, out.normal_modes, mode_angle, o.offsets, assigned_scratch);
  const ModeAssignment& assigned = *assigned_scratch;
  std::vector<OffsetPeak> peaks;
  for (size_t k = 0; k < out.normal_modes.size(); ++k) {
    const size_t first = k * size_t(o.offsets.bins);
    for (float d : FindOffsetPeaks(assigned.offset_counts.data() + first,
                                   assigned.offset_depth_cm.data() + first, o.offsets,
                                   o.tolerance, std::max<int64_t>(3, min_coarse / 2))) {
      if (peaks.size() < size_t(kMaxOffsetPeaks)) peaks.push_back({int(k) + 1, d});
    }
  }
  clock.Lap("offset peaks");
  const Image<uint16_t> classes =
      AssignOffsetClasses(context, coarse, assigned.mode, out.normal_modes, peaks, o.tolerance);
  const ComponentLabels components = LabelConnectedComponents(context, classes);
  clock.Lap("components");

  // Fit every component big enough to carry a plane estimate; small pieces are left to the
  // reassignment, which gives their pixels to a neighbouring plane or to none.
  std::vector<uint16_t> relabel;
  std::vector<Fit> fits = KeepFits(
      AccumulateSegmentMoments(context, coarse, components.labels, components.count),
      std::max<int64_t>(4, o.min_plane_pixels / 8 / per_coarse), &relabel);
  Image<uint16_t> labels = Relabel(components.labels, relabel);
  clock.Lap("fit");
  const float reassign_angle = float(o.reassign_angle_deg * kDegToRad);
  // Reassignment passes, then the planes refitted and those left without pixels dropped;
  // returns the kept planes' moments by their (new) label.
  auto reassign = [&](int passes) {
    for (int pass = 0; pass < passes; ++pass) {
      labels = ReassignToPlanes(context, coarse, labels, PlaneVectors(fits), o.membership,
                                reassign_angle, o.reassign_radius);
    }
    std::vector<SegmentMoments> kept;
    fits = KeepFits(AccumulateSegmentMoments(context, coarse, labels, int(fits.size())), 3,
                    &relabel, nullptr, &kept);
    labels = Relabel(labels, relabel);
    return kept;
  };
  std::vector<SegmentMoments> coarse_moments = reassign(o.reassign_passes);
  clock.Lap("fit and reassign");

  // Merge touching planes that are one, refit the unions, claim pixels once more.
  FitCache coarse_fits(coarse_moments.size());
  for (size_t k = 1; k <= fits.size(); ++k) coarse_fits.Set(k, fits[k - 1]);
  labels = Relabel(labels, MergePlanes(labels, 1, false, o, 1, &coarse_moments, &coarse_fits));
  fits = KeepFits(coarse_moments, 3, &relabel, &coarse_fits);
  labels = Relabel(labels, relabel);
  reassign(1);
  clock.Lap("merge");

  // Step 7: every full-resolution pixel picks among the planes around its coarse cell; the
  // full-resolution moments come from the same pass (and, on the device, the same submit).
  std::vector<SegmentMoments> moments;
  refine(labels, PlaneVectors(fits), refined, &moments);
  const Image<uint16_t>& full_labels = *refined;
  clock.Lap("refine");

  // Final statistics from the full-resolution points; drop small planes; number by size,
  // largest first.
  // Planes that only meet at full resolution (across a coarse cell), or whose full-resolution
  // fits agree better than their coarse ones, merge here; the unions' moments are sums.
  FitCache full_fits(moments.size());
  const std::vector<uint16_t> full_merge =
      MergePlanes(full_labels, 2, true, o, context.cpu_threads(), &moments, &full_fits);
  std::vector<Fit> final_fits(fits.size() + 1);
  for (size_t k = 1; k <= fits.size(); ++k) final_fits[k] = full_fits.Of(moments, k);
  // A pixel's footprint on its plane is z^3 / (fx fy d) (solid angle times range^2 over the
  // cosine of the incidence angle), summed as SegmentMoments::sum_z_cubed.
  std::vector<double> area(fits.size() + 1, 0.0);
  const double inv_fxfy = 1.0 / (double(intrinsics.fx) * double(intrinsics.fy));
  for (size_t k = 1; k <= fits.size(); ++k) {
    area[k] = moments[k].sum_z_cubed * inv_fxfy / std::max(final_fits[k].offset, 1e-3);
  }
  std::vector<uint16_t> order;
  for (size_t k = 1; k <= fits.size(); ++k) {
    if (final_fits[k].count >= o.min_plane_pixels && area[k] >= o.min_plane_area_m2) {
      order.push_back(uint16_t(k));
    }
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](uint16_t a, uint16_t b) { return moments[a].count > moments[b].count; });
  std::vector<uint16_t> final_label(fits.size() + 1, 0);
  for (size_t r = 0; r < order.size(); ++r) {
    const uint16_t k = order[r];
    final_label[k] = uint16_t(r + 1);
    const Fit& f = final_fits[k];
    Plane p;
    p.label = uint16_t(r + 1);
    p.normal = f.normal;
    p.offset_m = f.offset;
    p.centroid = f.centroid;
    p.inliers = moments[k].count;
    p.rms_m = f.rms;
    p.area_m2 = area[k];
    p.covariance = f.covariance;
    p.u_min = moments[k].u_min, p.v_min = moments[k].v_min;
    p.u_max = moments[k].u_max, p.v_max = moments[k].v_max;
    out.planes.push_back(p);
  }
  // One table from refined label to final label, applied on all threads.
  std::vector<uint16_t> to_final(full_merge.size());
  for (size_t k = 0; k < full_merge.size(); ++k) to_final[k] = final_label[full_merge[k]];
  const int64_t pixels = int64_t(full_labels.data.size());
#pragma omp parallel for num_threads(context.cpu_threads()) schedule(static)
  for (int64_t i = 0; i < pixels; ++i) {
    out.labels.data[size_t(i)] = to_final[full_labels.data[size_t(i)]];
  }
  clock.Lap("statistics");
}

// Step 7's thresholds from the pipeline's options.
RefineParams RefineParamsOf(const PlaneExtractionOptions& o) {
  RefineParams p;
  p.tolerance = o.membership;
  p.max_angle_rad = float(o.reassign_angle_deg * kDegToRad);
  p.max_disagreement_rad = float(o.normal_agreement_deg * kDegToRad);
  p.max_edge_angle_rad = float(o.edge_angle_deg * kDegToRad);
  p.edge_min_curvature = o.edge_min_curvature;
  p.radius = kRefineRadius;
  return p;
}

// Step 7 on a full-resolution map that is also the clustering map (level 0).
RefineStep RefineOn(Context& context, const NormalMap& map, const PlaneExtractionOptions& o) {
  return [&context, &map, &o](const Image<uint16_t>& coarse_labels,
                              const std::vector<Eigen::Vector4f>& planes, Image<uint16_t>* labels,
                              std::vector<SegmentMoments>* moments) {
    RefinePlaneLabels(context, map, map, coarse_labels, 0, planes, RefineParamsOf(o), labels,
                      moments);
  };
}

}  // namespace

PlaneSegmentation ExtractPlanes(Context& context, const NormalMap& normals,
                                const PinholeIntrinsics& intrinsics,
                                const PlaneExtractionOptions& options) {
  CheckOptions(options);
  intrinsics.Validate();
  PlaneSegmentation out;
  ModeAssignment assigned;
  Image<uint16_t> refined;
  Extract(context, normals.width, normals.height, RefineOn(context, normals, options), normals,
          0, intrinsics, options, &assigned, &refined, &out);
  return out;
}

PlaneExtractor::PlaneExtractor(Context& context, const PinholeIntrinsics& intrinsics,
                               const PlaneExtractionOptions& options)
    : context_(context), intrinsics_(intrinsics), options_(options) {

  CheckOptions(options_);
  intrinsics_.Validate();
  if (!(options_.normals.depth_scale > 0.f) || !std::isfinite(options_.normals.depth_scale)) {
    ThrowInvalidArgument("PlaneExtractionOptions::normals.depth_scale = " +
            std::to_string(options_.normals.depth_scale) + " must be finite and > 0");
  }
}

void PlaneExtractor::Extract(const DepthImageF32& depth_m, PlaneSegmentation* out) {
  CheckDepthImage(depth_m, options_.normals.non_finite_depth,
                  context_.backend() == Backend::kCpu ? context_.cpu_threads() : 1);
  ExtractChecked(depth_m, out);
}

void PlaneExtractor::ExtractChecked(const DepthImageF32& depth_m, PlaneSegmentation* out) {
  out->planes.clear();
  out->normal_modes.clear();
  out->stage_ms.clear();
  StageClock clock(out);
  // Tiny images get fewer levels (a level is at least 2x2 pixels here).
  int level = options_.cluster_level;
  while (level > 0 && std::min(depth_m.width, depth_m.height) < (2 << level)) --level;
  if (level == 0) {
    ComputeNormals(context_, depth_m, intrinsics_, options_.normals, &full_);
    clock.Lap("normals");
    vkslam::Extract(context_, depth_m.width, depth_m.height, RefineOn(context_, full_, options_),
                    full_, 0, intrinsics_, options_, &assigned_, &refined_, out);
    return;
  }
  NormalOptions coarse_options = options_.cluster_normals;
  coarse_options.depth_scale = options_.normals.depth_scale;
  coarse_options.min_depth_m = options_.normals.min_depth_m;
  coarse_options.max_depth_m = options_.normals.max_depth_m;
  coarse_options.max_depth_jump_ratio = options_.normals.max_depth_jump_ratio;
  coarse_options.non_finite_depth = NonFiniteDepth::kTreatAsInvalid;  // checked above
  BuildDepthPyramid(context_, depth_m, {level + 1, options_.normals.max_depth_jump_ratio},
                    &pyramid_);
  ComputeNormals(context_, pyramid_.back(), intrinsics_.AtLevel(level), coarse_options, &coarse_);
  clock.Lap("cluster normals");
  // Full-resolution normals only in the coarse cells where step 7 reads them (about a sixth of
  // a TUM frame's); the other pixels get their points. The labels are the same as with
  // normals everywhere (kernels/image/planes.h, RefineNormalCells). No full-resolution normal map is
  // kept: RefinePlaneLabelsFromDepth refines each row as its normals are computed (on the
  // device: in one submit).
  const RefineStep from_depth = [&](const Image<uint16_t>& coarse_labels,
                                    const std::vector<Eigen::Vector4f>& planes,
                                    Image<uint16_t>* labels, std::vector<SegmentMoments>* moments) {
    const RefineParams params = RefineParamsOf(options_);
    full_mask_.level = level;
    RefineNormalCells(coarse_, coarse_labels, planes, params, &full_mask_.cells,
                      context_.cpu_threads());
    RefinePlaneLabelsFromDepth(context_, depth_m, intrinsics_, options_.normals, full_mask_,
                               coarse_, coarse_labels, level, planes, params, labels, moments);
  };
  vkslam::Extract(context_, depth_m.width, depth_m.height, from_depth, coarse_, level,
                  intrinsics_, options_, &assigned_, &refined_, out);
}

void PlaneExtractor::Extract(const DepthImageU16& depth, PlaneSegmentation* out) {
  if (depth.width <= 0 || depth.height <= 0 || depth.data.size() != size_t(depth.width) * size_t(depth.height)) {
    ThrowInvalidArgument("ExtractPlanes: depth image " + std::to_string(depth.width) + "x" +
            std::to_string(depth.height) + " with " + std::to_string(depth.data.size()) + " pixels");
  }
  depth_m_.width = depth.width;
  depth_m_.height = depth.height;
  depth_m_.data.resize(depth.data.size());
  const float inv_scale = 1.f / options_.normals.depth_scale;
  const int64_t n = int64_t(depth.data.size());
#pragma omp parallel for num_threads(context_.cpu_threads()) schedule(static)
  for (int64_t i = 0; i < n; ++i) depth_m_.data[size_t(i)] = float(depth.data[size_t(i)]) * inv_scale;
  // 16-bit depths times a finite scale are finite and not negative: nothing to check.
  if (std::isfinite(65535.f * inv_scale)) {
    ExtractChecked(depth_m_, out);
  } else {
    Extract(depth_m_, out);
  }
}

PlaneSegmentation ExtractPlanes(Context& context, const DepthImageF32& depth_m,
                                const PinholeIntrinsics& intrinsics,
                                const PlaneExtractionOptions& options) {
  PlaneSegmentation out;
  PlaneExtractor(context, intrinsics, options).Extract(depth_m, &out);
  return out;
}

PlaneSegmentation ExtractPlanes(Context& context, const DepthImageU16& depth,
                                const PinholeIntrinsics& intrinsics,
                                const PlaneExtractionOptions& options) {
  PlaneSegmentation out;
  PlaneExtractor(context, intrinsics, options).Extract(depth, &out);
  return out;
}

}  // namespace vkslam
