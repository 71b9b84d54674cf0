// Plane extraction's host steps shared by its files (not installed): the plane fit of a
// segment's moments, the cache of those fits, keeping and relabelling segments, and the merge of
// touching segments that are one plane. Used by plane_extraction.cpp; defined in
// plane_fitting.cpp.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "vkslam/host/planes/plane_extraction.h"

namespace vkslam {
namespace internal {

constexpr double kDegToRad = M_PI / 180.0;

// A plane fitted to a segment's moments; count == 0 means "no plane".
struct Fit {
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  double offset = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double rms = 0.0;
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();
  int64_t count = 0;
};

// The least-squares plane of a segment's moments (centroid, smallest eigenvector of the scatter,
// normal facing the camera) with its RMS distance and the covariance of (n, d).
Fit FitPlane(const SegmentMoments& m);

// The fits as (n, d) in float, n renormalized: the plane list the pixel stages take.
std::vector<Eigen::Vector4f> PlaneVectors(const std::vector<Fit>& fits);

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
                          std::vector<SegmentMoments>* kept_moments = nullptr);

// labels with each label k replaced by map[k].
template <typename Label>
Image<uint16_t> Relabel(const Image<Label>& labels, const std::vector<uint16_t>& map) {
  Image<uint16_t> out(labels.width, labels.height, 0);
  for (size_t i = 0; i < labels.data.size(); ++i) out.data[i] = map[size_t(labels.data[i])];
  return out;
}

// Merges touching segments that are one plane (their union's fit adds little to each part's RMS
// distance) and, if `absorb`, thin segments that lie on a larger one (absorb_* options).
// Segments touch where a row or column steps from one label to another across at most `gap`
// unlabelled pixels. Pairs are
// tried in decreasing order of contact (then by label), each against the unions formed so far,
// so the result is deterministic. On return *moments holds each union's sums at its smallest
// label (and nothing at the others), and *fits their fits where known; returns old label ->
// that label.
std::vector<uint16_t> MergePlanes(const Image<uint16_t>& labels, int gap, bool absorb,
                                  const PlaneExtractionOptions& o, int threads,
                                  std::vector<SegmentMoments>* moments, FitCache* fits);

}  // namespace internal
}  // namespace vkslam
