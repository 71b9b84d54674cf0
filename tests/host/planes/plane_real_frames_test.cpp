// ExtractPlanes on the bundled real TUM frames against PCL OrganizedMultiPlaneSegmentation
// (the fixtures in tests/data/pcl_omps, written by `vkslam-bench --dump-pcl-planes`; PCL
// settings in tests/data/README.md).
//
// Acceptance bar (from the issue): every PCL region with >= 5000 pixels is found by one of our
// planes with IoU >= 0.8, and is not fragmented: exactly one of our planes covers >= 10% of its
// pixels. PCL is the reference here, not the truth: it leaves parts of surfaces unlabelled
// (the left half of the fr1/xyz desk), so IoU-p, the IoU over the pixels PCL assigns to some
// region, carries the bar: our pixels where PCL gives no verdict are not counted either way.
// Both IoUs are printed.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "vkslam/host/io/image_io.h"
#include "vkslam/host/planes/plane_extraction.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam {
namespace {

using testing::BackendTest;

constexpr double kRadToDeg = 180.0 / M_PI;
constexpr float kTumDepthScale = 5000.f;    // TUM depth PNG units per metre
// The bars: PCL regions of >= 5000 pixels, IoU >= 0.8, not fragmented.
constexpr int64_t kMinRegionPixels = 5000;
constexpr double kMinIou = 0.8;
constexpr double kFragmentFraction = 0.1;  // one of our planes holding >= 10% of a region

struct PclRegion {
  int label = 0;
  int64_t pixels = 0;                                 // pixels with the label in the PNG
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit, facing the camera, as Plane::normal
  double offset_m = 0;                                // n . x + d = 0, d >= 0
};

struct PclFixture {
  Image<uint16_t> labels;
  std::vector<PclRegion> regions;
};

// tests/data/<sequence>/depth/<stamp>.png -> tests/data/pcl_omps/<sequence>_<stamp>_pcl_omps*.
PclFixture ReadPclFixture(const std::string& depth_path) {
  namespace fs = std::filesystem;
  const fs::path path(depth_path);
  const std::string sequence = path.parent_path().parent_path().filename().string();
  const std::string stem = sequence + "_" + path.stem().string() + "_pcl_omps";
  const std::string json_path = testing::DataPath("pcl_omps/" + stem + ".json");
  std::ifstream file(json_path);
  if (!file) throw std::runtime_error("missing fixture '" + json_path + "'");
  const nlohmann::json json = nlohmann::json::parse(file);
  PclFixture fixture;
  fixture.labels =
      ReadDepthPng(testing::DataPath("pcl_omps/" + json.at("labels_png").get<std::string>()));
  const std::string source = "tests/data/" + sequence + "/depth/" + path.filename().string();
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

struct RegionScore {
  double iou = 0;             // best |R & P| / |R | P| over our planes P
  // The same over the pixels PCL assigns to some region: where PCL stops short of a surface (it
  // leaves half of a desk unlabelled), PCL gives no verdict on the rest.
  double iou_on_pcl_plane = 0;
  int best_plane = 0;         // our label with the best iou_on_pcl_plane, 0 if none overlaps
  double largest_cover = 0;   // largest fraction of the region's pixels one plane of ours holds
  int fragments = 0;          // our planes holding >= kFragmentFraction of the region's pixels
};

class PlaneRealFramesTest : public BackendTest {};

TEST_P(PlaneRealFramesTest, PclOmpsRegionsAreFoundWhole) {
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();  // 517.3, 516.5, 318.6, 255.3
  int regions_checked = 0;
  std::printf("[real] %-29s %3s %6s %-28s %5s %5s %-40s %5s %5s\n", "frame", "pcl", "pixels",
              "PCL normal, d (m)", "IoU", "IoU-p", "our best plane: label, normal, d, angle",
              "cover", "frags");
  for (const std::string& depth_path : testing::BundledTumDepthFrames()) {
    const DepthImageU16 depth = ReadDepthPng(depth_path);
    const PclFixture pcl = ReadPclFixture(depth_path);
    ASSERT_EQ(pcl.labels.width, depth.width) << depth_path;
    ASSERT_EQ(pcl.labels.height, depth.height) << depth_path;
    PlaneExtractionOptions options;  // defaults, but the TUM depth unit stated
    options.normals.depth_scale = kTumDepthScale;
    const PlaneSegmentation ours = ExtractPlanes(context(), depth, k, options);
    ASSERT_EQ(ours.labels.data.size(), depth.data.size());

    std::map<int, int64_t> pcl_count, our_count, our_unlabelled_by_pcl;
    std::map<std::pair<int, int>, int64_t> both;
    for (size_t i = 0; i < depth.data.size(); ++i) {
      const int p = pcl.labels.data[i], q = ours.labels.data[i];
      if (p != 0) ++pcl_count[p];
      if (q != 0) ++our_count[q];
      if (q != 0 && p == 0) ++our_unlabelled_by_pcl[q];
      if (p != 0 && q != 0) ++both[{p, q}];
    }
    const std::filesystem::path path(depth_path);
    const std::string frame =
        path.parent_path().parent_path().filename().string() + "/" + path.stem().string();
    for (const PclRegion& region : pcl.regions) {
      ASSERT_EQ(pcl_count[region.label], region.pixels)
          << frame << ": the fixture's PNG and JSON disagree on region " << region.label;
      if (region.pixels < kMinRegionPixels) continue;
      ++regions_checked;
      RegionScore score;
      for (const auto& [key, shared] : both) {
        if (key.first != region.label) continue;
        const double iou = double(shared) / double(region.pixels + our_count[key.second] - shared);
        score.iou = std::max(score.iou, iou);
        // Our pixels that PCL assigned to no region are not judged (PCL gives no verdict there).
        const int64_t judged = our_count[key.second] - our_unlabelled_by_pcl[key.second];
        const double iou_on_plane = double(shared) / double(region.pixels + judged - shared);
        if (iou_on_plane > score.iou_on_pcl_plane) {
          score.iou_on_pcl_plane = iou_on_plane;
          score.best_plane = key.second;
        }
        const double cover = double(shared) / double(region.pixels);
        score.largest_cover = std::max(score.largest_cover, cover);
        score.fragments += cover >= kFragmentFraction;
      }
      char pcl_text[64], our_text[64] = "none";
      std::snprintf(pcl_text, sizeof(pcl_text), "(%+.3f %+.3f %+.3f) %.3f", region.normal.x(),
                    region.normal.y(), region.normal.z(), region.offset_m);
      if (score.best_plane != 0) {
        const Plane& p = ours.planes[score.best_plane - 1];
        const double angle = std::acos(std::min(1.0, p.normal.dot(region.normal))) * kRadToDeg;
        std::snprintf(our_text, sizeof(our_text), "%d: (%+.3f %+.3f %+.3f) %.3f, %.1f deg",
                      p.label, p.normal.x(), p.normal.y(), p.normal.z(), p.offset_m, angle);
      }
      std::printf("[real] %-29s %3d %6lld %-28s %5.3f %5.3f %-40s %5.2f %5d\n", frame.c_str(),
                  region.label, static_cast<long long>(region.pixels), pcl_text, score.iou,
                  score.iou_on_pcl_plane, our_text, score.largest_cover, score.fragments);
      EXPECT_GE(score.iou_on_pcl_plane, kMinIou)
          << frame << ", PCL region " << region.label << " (" << region.pixels << " px)";
      EXPECT_EQ(score.fragments, 1)
          << frame << ", PCL region " << region.label << ": " << score.fragments
          << " of our planes each hold >= " << kFragmentFraction * 100 << "% of it";
    }
  }
  EXPECT_GT(regions_checked, 0) << "the fixtures hold no PCL region of >= " << kMinRegionPixels
                                << " pixels";
}

VKSLAM_INSTANTIATE_BACKENDS(PlaneRealFramesTest);

}  // namespace
}  // namespace vkslam
