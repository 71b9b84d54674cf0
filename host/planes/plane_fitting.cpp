// Plane extraction's plane fits and merging (plane_fitting_internal.h): a segment's plane from its
// moments, and the tests that join touching segments into one plane.
#include "vkslam/host/planes/plane_fitting_internal.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <numeric>
#include <utility>

#include <omp.h>

#include <Eigen/Eigenvalues>

namespace vkslam {
namespace internal {
namespace {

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
  if (o.absorb_distance_m <= 0.0 ||
      double(small.count) > o.absorb_max_fraction * double(large.count)) {
    return false;
  }
  if (fs.count == 0 || fl.count == 0) return false;
  if (fs.normal.dot(fl.normal) < std::cos(o.merge_angle_deg * kDegToRad)) return false;
  return RmsToPlane(small, fl.normal, fl.offset) <= o.absorb_distance_m;
}

}  // namespace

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

// Fits every label's moments (index 0 unused; from *cache where given) and keeps those with at
// least min_count pixels and a proper plane; returns the kept fits and the map old label -> new
// label (0 = dropped), and in *kept_moments (if given) the kept labels' moments by new label.
std::vector<Fit> KeepFits(const std::vector<SegmentMoments>& moments, int64_t min_count,
                          std::vector<uint16_t>* relabel, FitCache* cache,
                          std::vector<SegmentMoments>* kept_moments) {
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

}  // namespace internal
}  // namespace vkslam
