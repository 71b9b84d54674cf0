// The plane-coverage section of vkslam-bench: how our planes cover PCL
// OrganizedMultiPlaneSegmentation's regions on every shared real frame (the TUM folders and the
// organized PCL clouds of tests/support/shared_plane_frames.h, fixtures in tests/data/pcl_omps),
// judged as tests/support/pcl_region_cover.h states: per PCL region of >= 5000 pixels, covered
// >= 80% by one of our planes, not split (no second plane with >= 10%), at most 25% on other
// surfaces. The plane test asserts this on a dozen of these frames; here every frame is
// counted, per folder: regions that hold, frames whose regions all hold, and the failures by
// kind. CPU backend, default options; no peer runs (the fixtures hold PCL's output).
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace vkslam {
namespace bench {

struct PlaneCoverBenchOptions {
  std::string shared_dir;   // ../shared/data
  std::string fixture_dir;  // tests/data/pcl_omps
  int cpu_threads = 0;      // 0: the CPU backend's default
};

// Prints the table to stdout; returns it as JSON (the "plane_cover" key of the bench file), or
// an object with "skipped" when the shared data is not there.
nlohmann::json RunPlaneCoverBench(const PlaneCoverBenchOptions& options);

}  // namespace bench
}  // namespace vkslam
