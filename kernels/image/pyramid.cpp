// Validates BuildDepthPyramid's inputs once and dispatches to the chosen backend.
#include "vkslam/kernels/image/pyramid.h"

#include <cmath>
#include <sstream>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/kernels/image/pyramid_backends.h"

namespace vkslam {

std::string PyramidOptions::Validate() const {
  return FieldCheck("PyramidOptions")
      .InRange("levels", levels, 1, 16)
      .Rule(max_depth_jump_ratio > 0.f && max_depth_jump_ratio < 1.f, "max_depth_jump_ratio",
            max_depth_jump_ratio, "must be in (0, 1)")
      .problem();
}

std::vector<DepthImageF32> BuildDepthPyramid(Context& context, const DepthImageF32& depth_m,
                                             const PyramidOptions& options) {
  std::vector<DepthImageF32> levels;
  BuildDepthPyramid(context, depth_m, options, &levels);
  return levels;
}

void BuildDepthPyramid(Context& context, const DepthImageF32& depth_m,
                       const PyramidOptions& options, std::vector<DepthImageF32>* out) {
  auto invalid = [](const std::string& m) { throw Error(Error::Category::kInvalidArgument, m); };
  if (depth_m.width <= 0 || depth_m.height <= 0) invalid("pyramid input depth image is empty");
  if (depth_m.data.size() != size_t(depth_m.width) * size_t(depth_m.height)) {
    invalid("pyramid input has " + std::to_string(depth_m.data.size()) +
            " pixels but width x height = " + std::to_string(depth_m.width) + "x" +
            std::to_string(depth_m.height));
  }
  ThrowIfInvalid(options.Validate());
  int w = depth_m.width, h = depth_m.height;
  for (int l = 1; l < options.levels; ++l) {
    if (w == 1 && h == 1) {
      invalid("pyramid of " + std::to_string(options.levels) + " levels from " +
              std::to_string(depth_m.width) + "x" + std::to_string(depth_m.height) +
              ": level " + std::to_string(l) + " would be below 1x1");
    }
    w = internal::CoarserSize(w);
    h = internal::CoarserSize(h);
  }
  // A vectorised count first, on the CPU backend's threads; the scan below names the first one.
  size_t negative = 0;
  const int64_t n = int64_t(depth_m.data.size());
  const float* z = depth_m.data.data();
#pragma omp parallel for num_threads(context.cpu_threads()) reduction(+ : negative) \
    schedule(static) if (n > (int64_t(1) << 16))
  for (int64_t i = 0; i < n; ++i) negative += z[i] < 0.f;
  for (size_t i = 0; negative != 0 && i < depth_m.data.size(); ++i) {
    if (depth_m.data[i] < 0.f) {  // NaN compares false: it is "no measurement", as documented
      std::ostringstream s;
      s << "pyramid input depth at pixel (u=" << i % size_t(depth_m.width)
        << ", v=" << i / size_t(depth_m.width) << ") is negative: " << depth_m.data[i];
      invalid(s.str());
    }
  }
  if (context.backend() == Backend::kVulkan) {
    internal::BuildDepthPyramidVulkan(*context.vulkan(), depth_m, options, out);
  } else {
    internal::BuildDepthPyramidCpu(depth_m, options, context.cpu_threads(), out);
  }
}

}  // namespace vkslam
