// vkslam-bench section: plane coverage of PCL's regions on every shared frame
// (plane_cover_bench.h).
#include "plane_cover_bench.h"

#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "../tests/support/pcl_region_cover.h"
#include "../tests/support/shared_plane_frames.h"
#include "vkslam/engine/context.h"
#include "vkslam/host/planes/plane_extraction.h"

namespace vkslam {
namespace bench {
namespace {

struct FolderCover {
  int frames = 0, frames_holding = 0;
  int regions = 0, regions_holding = 0;
  int under_covered = 0, split = 0, other_surfaces = 0;  // a region can fail in several ways
};

}  // namespace

nlohmann::json RunPlaneCoverBench(const PlaneCoverBenchOptions& options) {
  namespace fs = std::filesystem;
  const std::vector<testing::SharedPlaneFrame> frames =
      testing::SharedPlaneFrames(options.shared_dir);
  if (frames.empty()) {
    std::printf("\n== plane coverage of PCL's regions: skipped, no shared frames under %s\n",
                options.shared_dir.c_str());
    return {{"skipped", "no shared frames under " + options.shared_dir}};
  }
  ContextOptions context_options;
  context_options.quiet = true;
  context_options.cpu_threads = options.cpu_threads;
  Context context(Backend::kCpu, context_options);
  std::map<std::string, FolderCover> folders;
  nlohmann::json failures = nlohmann::json::array();
  for (const testing::SharedPlaneFrame& frame : frames) {
    const testing::LoadedDepthFrame loaded =
        testing::LoadSharedPlaneFrame(options.shared_dir, frame);
    const testing::PclFixture pcl =
        testing::ReadPclFixture(options.fixture_dir, frame.FixtureStem(),
                                "../shared/data/" + frame.sequence + "/" + frame.file);
    const PlaneSegmentation ours = ExtractPlanes(context, loaded.depth_m, loaded.intrinsics);
    const testing::LabelOverlap overlap = testing::CountOverlap(pcl.labels, ours.labels);
    FolderCover& folder = folders[frame.sequence];
    ++folder.frames;
    bool all_hold = true;
    for (const testing::PclRegion& region : pcl.regions) {
      if (region.pixels < testing::kMinRegionPixels) continue;
      const testing::RegionCover judged =
          testing::JudgeRegionCover(pcl, region, overlap, ours, loaded.depth_m, loaded.intrinsics);
      ++folder.regions;
      if (judged.Holds()) {
        ++folder.regions_holding;
        continue;
      }
      all_hold = false;
      folder.under_covered += judged.cover < testing::kMinCover;
      folder.split += judged.second >= testing::kSplitFraction;
      folder.other_surfaces += judged.other_surface > testing::kMaxOtherSurface;
      failures.push_back({{"frame", frame.sequence + "/" + frame.file},
                          {"pcl_region", region.label},
                          {"pixels", region.pixels},
                          {"cover", judged.cover},
                          {"second", judged.second},
                          {"other_surface", judged.other_surface}});
    }
    folder.frames_holding += all_hold;
  }
  std::printf(
      "\n== plane coverage of PCL's regions (>= %lld px; holds = covered >= %.0f%% by one plane, "
      "no second >= %.0f%%, <= %.0f%% on other surfaces), every shared frame, CPU\n",
      static_cast<long long>(testing::kMinRegionPixels), 100 * testing::kMinCover,
      100 * testing::kSplitFraction, 100 * testing::kMaxOtherSurface);
  std::printf("%-22s %7s %14s %8s %15s %13s %6s %14s\n", "folder", "frames", "frames holding",
              "regions", "regions holding", "under-covered", "split", "other surfaces");
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& [name, f] : folders) {
    std::printf("%-22s %7d %14d %8d %15d %13d %6d %14d\n", name.c_str(), f.frames, f.frames_holding,
                f.regions, f.regions_holding, f.under_covered, f.split, f.other_surfaces);
    rows.push_back({{"folder", name},
                    {"frames", f.frames},
                    {"frames_holding", f.frames_holding},
                    {"regions", f.regions},
                    {"regions_holding", f.regions_holding},
                    {"under_covered", f.under_covered},
                    {"split", f.split},
                    {"other_surfaces", f.other_surfaces}});
  }
  return {{"judge", "tests/support/pcl_region_cover.h"},
          {"fixtures", options.fixture_dir},
          {"threads", context.cpu_threads()},
          {"folders", rows},
          {"failures", failures}};
}

}  // namespace bench
}  // namespace vkslam
