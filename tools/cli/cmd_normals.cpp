#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "cli_checks.h"
#include "commands.h"
#include "vkslam/engine/context.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/io/ply_writer.h"
#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/image/normals.h"

namespace vkslam {
namespace tools {
namespace {

NormalMethod ParseMethod(const std::string& text) {
  if (text == "cross") return NormalMethod::kCrossProduct;
  if (text == "pca") return NormalMethod::kCovariance;
  throw Error(Error::Category::kInvalidArgument,
              "--method '" + text +
                  "' is unknown; expected 'cross' (cross product of central differences) or "
                  "'pca' (covariance of a --window x --window neighbourhood)");
}

const char* MethodName(NormalMethod method) {
  return method == NormalMethod::kCrossProduct ? "cross" : "pca";
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const size_t mid = values.size() / 2;
  return values.size() % 2 == 1 ? values[mid] : 0.5 * (values[mid - 1] + values[mid]);
}

double Percent(size_t part, size_t whole) {
  return whole == 0 ? 0.0 : 100.0 * double(part) / double(whole);
}

}  // namespace

int RunNormalsCommand(const NormalsArgs& args) {
  if (args.repeat < 1) {
    throw Error(Error::Category::kInvalidArgument,
                "--repeat must be >= 1; got " + std::to_string(args.repeat));
  }
  RequireFlag(std::isfinite(args.depth_scale) && args.depth_scale > 0.f, "--depth-scale",
              args.depth_scale, "must be finite and > 0 (depth units per metre)");
  RequireFlag(args.max_jump > 0.f && args.max_jump < 1.f, "--max-jump", args.max_jump,
              "must be in (0, 1)");
  NormalOptions options;
  options.method = ParseMethod(args.method);
  if (options.method == NormalMethod::kCovariance) {
    RequireFlag(args.window == 3 || args.window == 5 || args.window == 7, "--window", args.window,
                "must be 3, 5 or 7");
  }
  options.window = args.window;
  options.max_depth_jump_ratio = args.max_jump;
  options.depth_scale = args.depth_scale;
  const PinholeIntrinsics intrinsics =
      ParseIntrinsicsFlag(args.intrinsics, TumFreiburg1Intrinsics());
  const Backend requested = ParseEnum<Backend>(args.backend);
  CheckInputIsNotDirectory(args.depth_path, "--depth");
  OutputFiles outputs({args.depth_path});
  outputs.Add(args.out_path, "--out");
  outputs.Add(args.ply_path, "--ply");

  const DepthImageU16 depth = ReadDepthPng(args.depth_path);
  const size_t pixel_count = depth.data.size();
  const size_t depth_count = pixel_count - size_t(std::count(depth.data.begin(),
                                                             depth.data.end(), uint16_t(0)));
  std::fprintf(stderr, "depth: '%s', %dx%d, %zu pixels with depth (%.1f%%)\n",
               args.depth_path.c_str(), depth.width, depth.height, depth_count,
               Percent(depth_count, pixel_count));

  ContextOptions context_options;
  context_options.quiet = true;
  Context context(requested, context_options);
  std::fprintf(stderr, "backend: %s on '%s' (%s)\n", EnumName(context.backend()),
               context.device_name().c_str(), context.selection_reason().c_str());
  std::fprintf(stderr, "method: %s, window %d, max-jump %g, depth-scale %g, intrinsics %s\n",
               MethodName(options.method), options.window, options.max_depth_jump_ratio,
               options.depth_scale, IntrinsicsText(intrinsics).c_str());

  using Clock = std::chrono::steady_clock;
  // Repeated runs reuse the output storage, as a per-frame caller would.
  NormalMap normals;
  if (args.repeat > 1) ComputeNormals(context, depth, intrinsics, options, &normals);
  std::vector<double> wall_ms;
  std::vector<double> device_ms;
  for (int run = 0; run < args.repeat; ++run) {
    const Clock::time_point start = Clock::now();
    ComputeNormals(context, depth, intrinsics, options, &normals);
    wall_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
    const double device_time_ms = context.last_device_time_ms();
    if (device_time_ms >= 0.0) device_ms.push_back(device_time_ms);
  }

  const size_t valid_count =
      size_t(std::count(normals.valid.begin(), normals.valid.end(), uint8_t(1)));
  std::fprintf(stderr, "valid normals: %zu of %zu pixels (%.1f%%)\n", valid_count, pixel_count,
               Percent(valid_count, pixel_count));
  const std::string runs =
      args.repeat > 1 ? "median of " + std::to_string(args.repeat) + " runs after 1 warm-up"
                      : "1 cold run";
  std::fprintf(stderr, "ComputeNormals wall time: %.3f ms (%s)\n", Median(wall_ms),
               runs.c_str());
  if (!device_ms.empty()) {
    std::fprintf(stderr, "device time: %.3f ms (%s)\n", Median(device_ms), runs.c_str());
  }

  WriteRgbPng(args.out_path, NormalsToColour(normals));
  std::fprintf(stderr, "wrote %s\n", args.out_path.c_str());
  if (!args.ply_path.empty()) {
    WritePlyWithNormals(args.ply_path, normals);
    std::fprintf(stderr, "wrote %s (%zu vertices)\n", args.ply_path.c_str(), valid_count);
  }
  outputs.Commit();
  return 0;
}

}  // namespace tools
}  // namespace vkslam
