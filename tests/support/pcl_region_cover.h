// How our planes cover PCL OrganizedMultiPlaneSegmentation's regions (the fixtures in
// tests/data/pcl_omps, written by `vkslam-bench --dump-pcl-planes`): the fixture reader and the
// issue's coverage judgement. Header-only, with no GoogleTest: the plane tests assert it on
// frames, the bench reports it over every shared frame (planes_bench.cpp), with the same rules.
//
// The judgement of one PCL region of >= kMinRegionPixels: covered >= kMinCover by one of our
// planes and not split (no second plane of ours holds >= kSplitFraction of it), both over the
// region's pixels less those of our planes that are clearly other surfaces: where one of our
// planes is tilted by more than kOtherSurfaceDeg from PCL's region and the region's pixels it
// holds lie at least kOtherSurfaceFit times closer (RMS) to it than to PCL's plane, they are
// another surface (a box side, the wall past a corner, a slanted object on the floor) that
// PCL's 2 cm refinement band took into the region. A split of one plane (stripes along the
// quantisation steps) gives labels whose pixels fit PCL's plane as well, so it is still judged.
// Coverage, not IoU: PCL stops regions at its curvature and connectivity limits (it cuts one
// floor into several regions), so where ours is larger PCL gives no verdict.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "vkslam/host/io/image_io.h"
#include "vkslam/host/planes/plane_extraction.h"
#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/core/image.h"

namespace vkslam::testing {

constexpr int64_t kMinRegionPixels = 5000;  // the bar: PCL regions of >= 5000 pixels
constexpr double kMinCover = 0.8;           // one plane of ours covers >= 80% of a region
constexpr double kSplitFraction = 0.1;      // a second plane holding >= 10% splits it
constexpr double kOtherSurfaceDeg = 10.0;
constexpr double kOtherSurfaceFit = 2.0;
// PCL's band reaches a few pixels past its plane's border: more than this share of a region on
// other surfaces would be our mistake, not PCL's (observed: up to 0.19, thin walls at corners).
constexpr double kMaxOtherSurface = 0.25;

struct PclRegion {
  int label = 0;
  int64_t pixels = 0;                                // pixels with the label in the PNG
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit, facing the camera, as Plane::normal
  double offset_m = 0;                               // n . x + d = 0, d >= 0
};

struct PclFixture {
  Image<uint16_t> labels;
  std::vector<PclRegion> regions;
};

// <dir>/<stem>.json and its label PNG; `source` must be the frame the JSON names.
inline PclFixture ReadPclFixture(const std::string& dir, const std::string& stem,
                                 const std::string& source) {
  const std::string json_path = dir + "/" + stem + ".json";
  std::ifstream file(json_path);
  if (!file) throw std::runtime_error("missing fixture '" + json_path + "'");
  const nlohmann::json json = nlohmann::json::parse(file);
  PclFixture fixture;
  fixture.labels = ReadDepthPng(dir + "/" + json.at("labels_png").get<std::string>());
  if (json.at("source").get<std::string>() != source) {
    throw std::runtime_error("fixture '" + json_path + "' is for another frame");
  }
  for (const nlohmann::json& r : json.at("regions")) {
    PclRegion region;
    region.label = r.at("label").get<int>();
    region.pixels = r.at("inliers").get<int64_t>();
    const std::vector<double> c = r.at("coefficients").get<std::vector<double>>();
    const Eigen::Vector3d n(c.at(0), c.at(1), c.at(2));
    const double sign = c.at(3) >= 0 ? 1.0 : -1.0;
    region.normal = sign * n / n.norm();
    region.offset_m = sign * c.at(3) / n.norm();
    fixture.regions.push_back(region);
  }
  return fixture;
}

// Pixel counts of one frame's two label images.
struct LabelOverlap {
  std::map<int, int64_t> pcl_count, our_count, our_unlabelled_by_pcl;
  std::map<std::pair<int, int>, int64_t> both;  // (PCL label, our label) -> pixels
};

inline LabelOverlap CountOverlap(const Image<uint16_t>& pcl, const Image<uint16_t>& ours) {
  LabelOverlap o;
  for (size_t i = 0; i < pcl.data.size(); ++i) {
    const int p = pcl.data[i], q = ours.data[i];
    if (p != 0) ++o.pcl_count[p];
    if (q != 0) ++o.our_count[q];
    if (q != 0 && p == 0) ++o.our_unlabelled_by_pcl[q];
    if (p != 0 && q != 0) ++o.both[{p, q}];
  }
  return o;
}

struct RegionCover {
  int64_t judged = 0;        // the region's pixels less those on other surfaces
  double other_surface = 0;  // share of the region's pixels on other surfaces of ours
  double cover = 0;          // largest share of the judged pixels one plane of ours holds
  double second = 0;         // the next largest
  bool Holds() const {
    return other_surface <= kMaxOtherSurface && cover >= kMinCover && second < kSplitFraction;
  }
};

// The judgement of `region` of `pcl` by our segmentation of the frame (depth in metres, seen
// by `k`); `overlap` is CountOverlap(pcl.labels, ours.labels).
inline RegionCover JudgeRegionCover(const PclFixture& pcl, const PclRegion& region,
                                    const LabelOverlap& overlap, const PlaneSegmentation& ours,
                                    const DepthImageF32& depth_m, const PinholeIntrinsics& k) {
  constexpr double kRadToDeg = 180.0 / M_PI;
  // RMS distance of the region's pixels held by each of our planes to that plane and to PCL's.
  std::map<int, double> sq_ours, sq_pcl;
  for (size_t i = 0; i < pcl.labels.data.size(); ++i) {
    const int q = ours.labels.data[i];
    if (pcl.labels.data[i] != region.label || q == 0) continue;
    const int u = int(i % size_t(pcl.labels.width)), v = int(i / size_t(pcl.labels.width));
    const double z = depth_m.data[i];
    const Eigen::Vector3d p((u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z);
    const Plane& plane = ours.planes[size_t(q) - 1];
    sq_ours[q] += std::pow(plane.normal.dot(p) + plane.offset_m, 2);
    sq_pcl[q] += std::pow(region.normal.dot(p) + region.offset_m, 2);
  }
  std::vector<int64_t> shares;  // pixels of the region each judged plane of ours holds
  int64_t other_surface = 0;
  for (const auto& [key, shared] : overlap.both) {
    if (key.first != region.label) continue;
    const Plane& plane = ours.planes[size_t(key.second) - 1];
    const double tilt_deg =
        std::acos(std::min(1.0, std::abs(plane.normal.dot(region.normal)))) * kRadToDeg;
    const double rms_ours = std::sqrt(sq_ours[key.second] / double(shared));
    const double rms_pcl = std::sqrt(sq_pcl[key.second] / double(shared));
    if (tilt_deg > kOtherSurfaceDeg && rms_pcl >= kOtherSurfaceFit * rms_ours) {
      other_surface += shared;
    } else {
      shares.push_back(shared);
    }
  }
  std::sort(shares.rbegin(), shares.rend());
  RegionCover out;
  out.judged = region.pixels - other_surface;
  out.other_surface = double(other_surface) / double(region.pixels);
  const double judged = double(std::max<int64_t>(out.judged, 1));
  out.cover = shares.empty() ? 0.0 : double(shares[0]) / judged;
  out.second = shares.size() < 2 ? 0.0 : double(shares[1]) / judged;
  return out;
}

}  // namespace vkslam::testing
