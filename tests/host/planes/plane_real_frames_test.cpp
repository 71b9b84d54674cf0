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
//
// The shared frames (tests/support/shared_plane_frames.h AssertedSharedPlaneFrames: TUM fr1/rpy
// frames with walls at 3-4 m, the PCL test clouds of a stereo table top and a Kinect office),
// read from ../shared/data, skipped without it: every PCL region of >= 5000 pixels covered >= 80%
// by one of our planes and not split, as tests/support/pcl_region_cover.h judges it (the bench
// reports the same judgement over every shared frame).
// VKSLAM_PLANES_DUMP_DIR=DIR writes our label images there (<fixture stem>_ours.png) to compare
// with the fixtures' PNGs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "vkslam/host/io/image_io.h"
#include "vkslam/host/planes/plane_extraction.h"
#include "vkslam/tests/support/pcl_region_cover.h"
#include "vkslam/tests/support/shared_plane_frames.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam {
namespace {

using testing::BackendTest;

constexpr double kRadToDeg = 180.0 / M_PI;
constexpr float kTumDepthScale = 5000.f;    // TUM depth PNG units per metre
// The bundled frames' bar (from the issue): IoU >= 0.8, not fragmented.
constexpr double kMinIou = 0.8;

using testing::CountOverlap;
using testing::kMinRegionPixels;
using testing::kSplitFraction;
using testing::LabelOverlap;
using testing::PclFixture;
using testing::PclRegion;

// tests/data/<sequence>/depth/<stamp>.png -> tests/data/pcl_omps/<sequence>_<stamp>_pcl_omps*.
PclFixture ReadBundledPclFixture(const std::string& depth_path) {
  const std::filesystem::path path(depth_path);
  const std::string sequence = path.parent_path().parent_path().filename().string();
  return testing::ReadPclFixture(testing::DataPath("pcl_omps"),
                                 sequence + "_" + path.stem().string() + "_pcl_omps",
                                 "tests/data/" + sequence + "/depth/" + path.filename().string());
}

struct RegionScore {
  double iou = 0;             // best |R & P| / |R | P| over our planes P
  // The same over the pixels PCL assigns to some region: where PCL stops short of a surface (it
  // leaves half of a desk unlabelled), PCL gives no verdict on the rest.
  double iou_on_pcl_plane = 0;
  int best_plane = 0;         // our label with the best iou_on_pcl_plane, 0 if none overlaps
  double largest_cover = 0;   // largest fraction of the region's pixels one plane of ours holds
  double second_cover = 0;    // the next largest
  int fragments = 0;          // our planes holding >= kSplitFraction of the region's pixels
};

RegionScore ScoreRegion(const LabelOverlap& o, const PclRegion& region) {
  RegionScore score;
  for (const auto& [key, shared] : o.both) {
    if (key.first != region.label) continue;
    const int64_t ours = o.our_count.at(key.second);
    const double iou = double(shared) / double(region.pixels + ours - shared);
    score.iou = std::max(score.iou, iou);
    // Our pixels that PCL assigned to no region are not judged (PCL gives no verdict there).
    const auto unjudged = o.our_unlabelled_by_pcl.find(key.second);
    const int64_t judged =
        ours - (unjudged == o.our_unlabelled_by_pcl.end() ? 0 : unjudged->second);
    const double iou_on_plane = double(shared) / double(region.pixels + judged - shared);
    if (iou_on_plane > score.iou_on_pcl_plane) {
      score.iou_on_pcl_plane = iou_on_plane;
      score.best_plane = key.second;
    }
    const double cover = double(shared) / double(region.pixels);
    score.second_cover = std::max(score.second_cover, std::min(cover, score.largest_cover));
    score.largest_cover = std::max(score.largest_cover, cover);
    score.fragments += cover >= kSplitFraction;
  }
  return score;
}

// One printed row per region: PCL's plane, our best one (by IoU-p) and the angle between them.
void PrintRegion(const std::string& frame, const PclRegion& region, const RegionScore& score,
                 const PlaneSegmentation& ours) {
  char pcl_text[64], our_text[64] = "none";
  std::snprintf(pcl_text, sizeof(pcl_text), "(%+.3f %+.3f %+.3f) %.3f", region.normal.x(),
                region.normal.y(), region.normal.z(), region.offset_m);
  if (score.best_plane != 0) {
    const Plane& p = ours.planes[score.best_plane - 1];
    const double angle = std::acos(std::min(1.0, p.normal.dot(region.normal))) * kRadToDeg;
    std::snprintf(our_text, sizeof(our_text), "%d: (%+.3f %+.3f %+.3f) %.3f, %.1f deg", p.label,
                  p.normal.x(), p.normal.y(), p.normal.z(), p.offset_m, angle);
  }
  std::printf("[real] %-42s %3d %6lld %-28s %5.3f %5.3f %-40s %5.2f %5.2f %5d\n", frame.c_str(),
              region.label, static_cast<long long>(region.pixels), pcl_text, score.iou,
              score.iou_on_pcl_plane, our_text, score.largest_cover, score.second_cover,
              score.fragments);
}

void PrintHeader() {
  std::printf("[real] %-42s %3s %6s %-28s %5s %5s %-40s %5s %5s %5s\n", "frame", "pcl", "pixels",
              "PCL normal, d (m)", "IoU", "IoU-p", "our best plane: label, normal, d, angle",
              "cover", "2nd", "frags");
}

class PlaneRealFramesTest : public BackendTest {};

TEST_P(PlaneRealFramesTest, PclOmpsRegionsAreFoundWhole) {
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();  // 517.3, 516.5, 318.6, 255.3
  int regions_checked = 0;
  PrintHeader();
  for (const std::string& depth_path : testing::BundledTumDepthFrames()) {
    const DepthImageU16 depth = ReadDepthPng(depth_path);
    const PclFixture pcl = ReadBundledPclFixture(depth_path);
    ASSERT_EQ(pcl.labels.width, depth.width) << depth_path;
    ASSERT_EQ(pcl.labels.height, depth.height) << depth_path;
    PlaneExtractionOptions options;  // defaults, but the TUM depth unit stated
    options.normals.depth_scale = kTumDepthScale;
    const PlaneSegmentation ours = ExtractPlanes(context(), depth, k, options);
    ASSERT_EQ(ours.labels.data.size(), depth.data.size());
    const LabelOverlap overlap = CountOverlap(pcl.labels, ours.labels);
    const std::filesystem::path path(depth_path);
    const std::string frame =
        path.parent_path().parent_path().filename().string() + "/" + path.stem().string();
    for (const PclRegion& region : pcl.regions) {
      const auto count = overlap.pcl_count.find(region.label);
      ASSERT_EQ(count == overlap.pcl_count.end() ? 0 : count->second, region.pixels)
          << frame << ": the fixture's PNG and JSON disagree on region " << region.label;
      if (region.pixels < kMinRegionPixels) continue;
      ++regions_checked;
      const RegionScore score = ScoreRegion(overlap, region);
      PrintRegion(frame, region, score, ours);
      EXPECT_GE(score.iou_on_pcl_plane, kMinIou)
          << frame << ", PCL region " << region.label << " (" << region.pixels << " px)";
      EXPECT_EQ(score.fragments, 1)
          << frame << ", PCL region " << region.label << ": " << score.fragments
          << " of our planes each hold >= " << kSplitFraction * 100 << "% of it";
    }
  }
  EXPECT_GT(regions_checked, 0) << "the fixtures hold no PCL region of >= " << kMinRegionPixels
                                << " pixels";
}

std::string SharedDataDir() {
  const char* env = std::getenv("VKSLAM_SHARED_DATA");
  return env != nullptr ? env : VKSLAM_SHARED_DATA_DIR;
}

TEST_P(PlaneRealFramesTest, SharedFramesPclRegionsAreCoveredByOnePlane) {
  const std::string shared = SharedDataDir();
  int frames = 0, regions_checked = 0;
  PrintHeader();
  for (const testing::SharedPlaneFrame& frame : testing::AssertedSharedPlaneFrames()) {
    const std::string path = shared + "/" + frame.sequence + "/" + frame.file;
    if (!std::ifstream(path).good()) continue;
    ++frames;
    const testing::LoadedDepthFrame loaded = testing::LoadSharedPlaneFrame(shared, frame);
    const PclFixture pcl =
        testing::ReadPclFixture(testing::DataPath("pcl_omps"), frame.FixtureStem(),
                                "../shared/data/" + frame.sequence + "/" + frame.file);
    ASSERT_EQ(pcl.labels.width, loaded.depth_m.width) << path;
    ASSERT_EQ(pcl.labels.height, loaded.depth_m.height) << path;
    const PlaneSegmentation ours = ExtractPlanes(context(), loaded.depth_m, loaded.intrinsics);
    const LabelOverlap overlap = CountOverlap(pcl.labels, ours.labels);
    const std::string name = frame.sequence + "/" + frame.file;
    if (const char* dir = std::getenv("VKSLAM_PLANES_DUMP_DIR")) {  // labels, for diagnosis
      WriteDepthPng(std::string(dir) + "/" + frame.FixtureStem() + "_ours.png", ours.labels);
    }
    for (const PclRegion& region : pcl.regions) {
      const auto count = overlap.pcl_count.find(region.label);
      ASSERT_EQ(count == overlap.pcl_count.end() ? 0 : count->second, region.pixels)
          << name << ": the fixture's PNG and JSON disagree on region " << region.label;
      if (region.pixels < kMinRegionPixels) continue;
      ++regions_checked;
      const RegionScore score = ScoreRegion(overlap, region);
      PrintRegion(name, region, score, ours);
      const testing::RegionCover judged =
          testing::JudgeRegionCover(pcl, region, overlap, ours, loaded.depth_m, loaded.intrinsics);
      std::printf(
          "[cover] %-42s %3d %6lld: judged %6lld px (other surfaces %5.2f), cover %5.3f, "
          "second %5.3f\n",
          name.c_str(), region.label, static_cast<long long>(region.pixels),
          static_cast<long long>(judged.judged), judged.other_surface, judged.cover, judged.second);
      EXPECT_LE(judged.other_surface, testing::kMaxOtherSurface)
          << name << ", PCL region " << region.label << ": most of it on other planes of ours";
      EXPECT_GE(judged.cover, testing::kMinCover)
          << name << ", PCL region " << region.label << " (" << region.pixels << " px)";
      EXPECT_LT(judged.second, kSplitFraction)
          << name << ", PCL region " << region.label << " is split: a second plane of ours "
          << "holds " << judged.second * 100 << "% of it";
    }
  }
  if (frames == 0) GTEST_SKIP() << shared << " holds none of the shared plane frames";
  EXPECT_GT(regions_checked, 0) << "the fixtures hold no PCL region of >= " << kMinRegionPixels
                                << " pixels";
}

VKSLAM_INSTANTIATE_BACKENDS(PlaneRealFramesTest);

}  // namespace
}  // namespace vkslam
