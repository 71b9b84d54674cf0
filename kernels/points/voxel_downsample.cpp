// Validates VoxelDownsample's inputs once and runs it on the context's backend.
#include "vkslam/kernels/points/voxel_downsample.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "vkslam/engine/error.h"
#include "vkslam/kernels/search/spatial_grid_backends.h"

namespace vkslam {

PointCloud VoxelDownsample(Context& context, const PointCloud& cloud, float voxel_size_m) {
  if (!(std::isfinite(voxel_size_m) && voxel_size_m > 0.f)) {
    std::ostringstream s;
    s << "VoxelDownsample: voxel_size_m = " << voxel_size_m << " must be finite and > 0";
    throw Error(Error::Category::kInvalidArgument, s.str());
  }
  PointCloudRequirements requirements;
  requirements.min_points = 1;
  CheckPointCloud(cloud, "cloud", requirements);
  internal::CheckGridCoordinates(cloud.points, voxel_size_m, "cloud");
  constexpr size_t kMaxPoints = size_t(1) << 24;  // MeanWide's divisor bound
  if (cloud.size() >= kMaxPoints) {
    throw Error(Error::Category::kUnsupported,
                "VoxelDownsample: cloud has " + std::to_string(cloud.size()) +
                    " points; at most " + std::to_string(kMaxPoints - 1) + " are supported");
  }
  internal::VoxelInputs in;
  in.cloud = &cloud;
  in.voxel_size_m = voxel_size_m;
  if (cloud.has_intensities()) {
    const auto range = std::minmax_element(cloud.intensities.begin(), cloud.intensities.end());
    in.intensity_low = *range.first;
    // A constant intensity still needs a positive range; its step then never matters.
    in.intensity_range = std::max(*range.second - *range.first, 1e-30f);
    if (!std::isfinite(in.intensity_range)) {
      throw Error(Error::Category::kInvalidArgument,
                  "cloud: intensities span more than the float range");
    }
  }
  PointCloud out;
  if (context.backend() == Backend::kVulkan) {
    internal::VoxelDownsampleVulkan(*context.vulkan(), in, &out);
  } else {
    internal::VoxelDownsampleCpu(in, context.cpu_threads(), &out);
  }
  out.width = int(out.points.size());
  out.height = 1;
  return out;
}

}  // namespace vkslam
