// Validates ComputeNormals' inputs once and dispatches to the chosen backend.
#include "vkslam/kernels/image/normals.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/kernels/core/shader_packing_internal.h"
#include "vkslam/kernels/image/normals_backends.h"

namespace vkslam {
namespace {

template <typename T>
void CheckImage(const Image<T>& depth, const char* what) {
  if (depth.width <= 0 || depth.height <= 0) {
    ThrowInvalidArgument(std::string(what) + " is empty (" + std::to_string(depth.width) + "x" +
            std::to_string(depth.height) + ")");
  }
  if (depth.data.size() != size_t(depth.width) * size_t(depth.height)) {
    ThrowInvalidArgument(std::string(what) + " has " + std::to_string(depth.data.size()) +
            " pixels but width x height = " + std::to_string(depth.width) + "x" +
            std::to_string(depth.height));
  }
}

void CheckFloatDepth(const DepthImageF32& depth, NonFiniteDepth non_finite, int threads) {
  // A branch-free count first (vectorised; the common case is a clean image), the scan for the
  // first offending pixel only when there is one.
  const bool error_on_non_finite = non_finite == NonFiniteDepth::kError;
  size_t bad = 0;
  const int64_t n = int64_t(depth.data.size());
  const float* z_all = depth.data.data();
  // Large images are counted by the CPU backend's threads (a VGA frame takes ~0.1 ms on one).
#pragma omp parallel for num_threads(threads) reduction(+ : bad) schedule(static) \
    if (threads > 1 && n > (int64_t(1) << 16))
  for (int64_t i = 0; i < n; ++i) {
    const float z = z_all[i];
    const bool finite = std::abs(z) <= std::numeric_limits<float>::max();  // false for NaN, inf
    bad += (finite & (z < 0.f)) | (!finite & error_on_non_finite);
  }
  if (bad == 0) return;
  for (size_t i = 0; i < depth.data.size(); ++i) {
    const float z = depth.data[i];
    const bool finite = std::isfinite(z);
    if ((finite && z < 0.f) || (!finite && non_finite == NonFiniteDepth::kError)) {
      std::ostringstream s;
      s << "depth at pixel (u=" << i % size_t(depth.width) << ", v=" << i / size_t(depth.width)
        << ") is " << z << (finite ? ": negative depth" : ": not finite (non_finite_depth = kError)");
      ThrowInvalidArgument(s.str());
    }
  }
}

// Threads for the input checks: the CPU backend's (on the Vulkan backend one, so no OpenMP
// team competes with the device's worker threads; see normals_vk.cpp, CopyResults).
int CheckThreads(const Context& context) {
  return context.backend() == Backend::kCpu ? context.cpu_threads() : 1;
}

void Run(Context& context, const internal::RawDepth& raw, const PinholeIntrinsics& k,
         const NormalOptions& o, const NormalCellMask* cell_mask, NormalMap* out) {
  if (out == nullptr) ThrowInvalidArgument("ComputeNormals: output NormalMap pointer is null");
  const internal::PreparedNormals prepared = internal::PrepareNormals(raw, k, o, cell_mask);
  const size_t n = size_t(raw.width) * size_t(raw.height);
  out->width = raw.width;
  out->height = raw.height;
  out->points.resize(n);
  out->normals.resize(n);
  out->valid.resize(n);
  if (context.backend() == Backend::kVulkan) {
    internal::ComputeNormalsVulkan(*context.vulkan(), raw, prepared.push, prepared.mask,
                                   prepared.cells, o.method, out);
  } else {
    internal::ComputeNormalsCpu(raw, prepared.push, prepared.mask, prepared.cells, o.method,
                                context.cpu_threads(), out);
  }
}

}  // namespace

std::string NormalOptions::Validate() const {
  FieldCheck check("NormalOptions");
  check.NamedValue("method", method, "NormalMethod");
  if (method == NormalMethod::kCovariance) {
    check.Rule(window == 3 || window == 5 || window == 7, "window", std::to_string(window),
               "must be 3, 5 or 7");
    if (min_neighbours != 0 && !(min_neighbours > window && min_neighbours <= window * window)) {
      const std::string w = std::to_string(window);
      check.Rule(false, "min_neighbours", std::to_string(min_neighbours),
                 "must be in [" + std::to_string(window + 1) + ", " +
                     std::to_string(window * window) + "] for a " + w + "x" + w +
                     " window (or 0 for the default)");
    }
  }
  return check
      .Rule(max_depth_jump_ratio > 0.f && max_depth_jump_ratio < 1.f, "max_depth_jump_ratio",
            max_depth_jump_ratio, "must be in (0, 1)")
      .Positive("depth_scale", depth_scale)
      .Rule(min_depth_m >= 0.f, "min_depth_m", min_depth_m, "must be >= 0")
      .Above("max_depth_m", max_depth_m, "min_depth_m", min_depth_m)
      .NamedValue("non_finite_depth", non_finite_depth, "NonFiniteDepth")
      .problem();
}

internal::PreparedNormals internal::PrepareNormals(const internal::RawDepth& raw,
                                                   const PinholeIntrinsics& k,
                                                   const NormalOptions& o,
                                                   const NormalCellMask* cell_mask) {
  k.Validate();
  ThrowIfInvalid(o.Validate());
  internal::PreparedNormals out;
  shader::NormalsPush& push = out.push;
  push.camera = internal::PackCamera(k);
  push.depth_range = shader::vec4(o.min_depth_m, o.max_depth_m, 0.0f, 0.0f);
  const int radius = o.window / 2;
  const int min_neighbours =
      o.min_neighbours != 0 ? o.min_neighbours : (o.window * o.window + 1) / 2;
  push.size_window = shader::ivec4(raw.width, raw.height, radius, min_neighbours);
  push.depth_format =
      shader::vec4(o.max_depth_jump_ratio, 1.0f / o.depth_scale, raw.is_float ? 1.f : 0.f, 0.f);
  if (cell_mask != nullptr) {
    const Image<uint8_t>& c = cell_mask->cells;
    const int level = cell_mask->level;
    if (level < 0 || level > 8) {
      ThrowInvalidArgument("NormalCellMask::level = " + std::to_string(level) + " must be in [0, 8]");
    }
    // Every cell must hold a pixel: ((cells - 1) << level) inside the image on both axes.
    if (c.width <= 0 || c.height <= 0 || c.data.size() != size_t(c.width) * size_t(c.height) ||
        (int64_t(c.width - 1) << level) >= raw.width ||
        (int64_t(c.height - 1) << level) >= raw.height) {
      ThrowInvalidArgument("NormalCellMask: " + std::to_string(c.width) + "x" + std::to_string(c.height) +
              " cells (" + std::to_string(c.data.size()) + " values) at level " +
              std::to_string(level) + " do not tile a " + std::to_string(raw.width) + "x" +
              std::to_string(raw.height) + " image");
    }
    out.mask.cells = shader::ivec4(1, level, c.width, c.height);
    out.cells = c.data.data();
  }
  return out;
}

void ComputeNormals(Context& context, const DepthImageU16& depth,
                    const PinholeIntrinsics& intrinsics, const NormalOptions& options,
                    NormalMap* out) {
  CheckImage(depth, "depth image");
  Run(context, {depth.data.data(), false, depth.width, depth.height}, intrinsics, options,
      nullptr, out);
}

void ComputeNormals(Context& context, const DepthImageF32& depth_m,
                    const PinholeIntrinsics& intrinsics, const NormalOptions& options,
                    NormalMap* out) {
  CheckImage(depth_m, "depth image (metres)");
  CheckFloatDepth(depth_m, options.non_finite_depth, CheckThreads(context));
  Run(context, {depth_m.data.data(), true, depth_m.width, depth_m.height}, intrinsics, options,
      nullptr, out);
}

void CheckDepthImage(const DepthImageF32& depth_m, NonFiniteDepth non_finite, int threads) {
  CheckImage(depth_m, "depth image (metres)");
  CheckFloatDepth(depth_m, non_finite, threads);
}

void ComputeNormals(Context& context, const DepthImageF32& depth_m,
                    const PinholeIntrinsics& intrinsics, const NormalOptions& options,
                    const NormalCellMask& mask, NormalMap* out) {
  CheckImage(depth_m, "depth image (metres)");
  CheckFloatDepth(depth_m, options.non_finite_depth, CheckThreads(context));
  Run(context, {depth_m.data.data(), true, depth_m.width, depth_m.height}, intrinsics, options,
      &mask, out);
}

NormalMap ComputeNormals(Context& context, const DepthImageU16& depth,
                         const PinholeIntrinsics& intrinsics, const NormalOptions& options) {
  NormalMap out;
  ComputeNormals(context, depth, intrinsics, options, &out);
  return out;
}

NormalMap ComputeNormals(Context& context, const DepthImageF32& depth_m,
                         const PinholeIntrinsics& intrinsics, const NormalOptions& options) {
  NormalMap out;
  ComputeNormals(context, depth_m, intrinsics, options, &out);
  return out;
}

}  // namespace vkslam
