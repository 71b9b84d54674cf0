#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_checks.h"
#include "commands.h"
#include "json_file.h"
#include "label_overlay.h"
#include "vkslam/engine/context.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/planes/plane_extraction.h"
#include "vkslam/kernels/core/camera.h"

namespace vkslam {
namespace tools {
namespace {

using Json = nlohmann::ordered_json;

Json Vector(const Eigen::Vector3d& x) { return Json::array({x.x(), x.y(), x.z()}); }

Json PlaneToJson(const Plane& p) {
  Json covariance = Json::array();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) covariance.push_back(p.covariance(r, c));
  }
  return Json{{"label", p.label},
              {"normal", Vector(p.normal)},
              {"offset_m", p.offset_m},
              {"centroid", Vector(p.centroid)},
              {"inliers", p.inliers},
              {"rms_m", p.rms_m},
              {"area_m2", p.area_m2},
              {"covariance", covariance},
              {"bbox", {{"u_min", p.u_min}, {"v_min", p.v_min}, {"u_max", p.u_max},
                        {"v_max", p.v_max}}}};
}

}  // namespace

int RunPlanesCommand(const PlanesArgs& args) {
  RequireFlag(std::isfinite(args.depth_scale) && args.depth_scale > 0.f, "--depth-scale",
              args.depth_scale, "must be finite and > 0 (depth units per metre)");
  RequireFlag(args.min_plane_pixels >= 3, "--min-plane-pixels", args.min_plane_pixels,
              "must be >= 3");
  const PinholeIntrinsics intrinsics =
      ParseIntrinsicsFlag(args.intrinsics, TumFreiburg1Intrinsics());
  const Backend requested = ParseEnum<Backend>(args.backend);
  CheckInputIsNotDirectory(args.depth_path, "--depth");
  if (!args.rgb_path.empty()) CheckInputIsNotDirectory(args.rgb_path, "--rgb");
  OutputFiles outputs({args.depth_path, args.rgb_path});
  outputs.Add(args.labels_path, "--labels");
  outputs.Add(args.overlay_path, "--overlay");
  outputs.Add(args.json_path, "--json");
  PlaneExtractionOptions options;
  options.normals.depth_scale = args.depth_scale;
  options.min_plane_pixels = args.min_plane_pixels;

  const DepthImageU16 depth = ReadDepthPng(args.depth_path);
  RgbImage rgb;
  if (!args.rgb_path.empty()) {
    rgb = ReadRgbPng(args.rgb_path);
    if (rgb.width != depth.width || rgb.height != depth.height) {
      throw Error(Error::Category::kInvalidArgument,
                  "--rgb '" + args.rgb_path + "' is " + std::to_string(rgb.width) + "x" +
                      std::to_string(rgb.height) + " but --depth '" + args.depth_path +
                      "' is " + std::to_string(depth.width) + "x" +
                      std::to_string(depth.height) + "; they must be the same size");
    }
  }
  const size_t pixel_count = depth.data.size();
  const size_t depth_count =
      pixel_count - size_t(std::count(depth.data.begin(), depth.data.end(), uint16_t(0)));
  std::fprintf(stderr, "depth: '%s', %dx%d, %zu pixels with depth (%.1f%%)\n",
               args.depth_path.c_str(), depth.width, depth.height, depth_count,
               pixel_count == 0 ? 0.0 : 100.0 * double(depth_count) / double(pixel_count));

  ContextOptions context_options;
  context_options.quiet = true;
  Context context(requested, context_options);
  std::fprintf(stderr, "backend: %s on '%s' (%s)\n", EnumName(context.backend()),
               context.device_name().c_str(), context.selection_reason().c_str());
  std::fprintf(stderr, "intrinsics %s, depth-scale %g, min-plane-pixels %d\n",
               IntrinsicsText(intrinsics).c_str(), args.depth_scale, options.min_plane_pixels);

  const auto start = std::chrono::steady_clock::now();
  const PlaneSegmentation result = ExtractPlanes(context, depth, intrinsics, options);
  const double total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();

  int64_t labelled = 0;
  for (uint16_t l : result.labels.data) labelled += l != 0;
  std::fprintf(stderr, "%zu planes, %lld pixels labelled (%.1f%% of pixels with depth), %zu "
               "normal modes\n",
               result.planes.size(), static_cast<long long>(labelled),
               depth_count == 0 ? 0.0 : 100.0 * double(labelled) / double(depth_count),
               result.normal_modes.size());
  std::fprintf(stderr, "%5s %8s %8s %8s %8s %8s %9s %8s %8s  %s\n", "label", "nx", "ny", "nz",
               "d_m", "inliers", "area_m2", "rms_mm", "cz_m", "bbox u,v..u,v");
  for (const Plane& p : result.planes) {
    std::fprintf(stderr, "%5u %8.4f %8.4f %8.4f %8.4f %8lld %9.4f %8.2f %8.3f  %d,%d..%d,%d\n",
                 unsigned(p.label), p.normal.x(), p.normal.y(), p.normal.z(), p.offset_m,
                 static_cast<long long>(p.inliers), p.area_m2, 1e3 * p.rms_m, p.centroid.z(),
                 p.u_min, p.v_min, p.u_max, p.v_max);
  }
  std::fprintf(stderr, "stage times (ms, one cold call):");
  for (const auto& stage : result.stage_ms) {
    std::fprintf(stderr, " %s %.2f", stage.first.c_str(), stage.second);
  }
  std::fprintf(stderr, "; ExtractPlanes total %.2f ms\n", total_ms);

  if (!args.labels_path.empty()) {
    WriteDepthPng(args.labels_path, result.labels);  // 16-bit greyscale, values unchanged
    std::fprintf(stderr, "wrote %s\n", args.labels_path.c_str());
  }
  if (!args.overlay_path.empty()) {
    const RgbImage background = rgb.empty() ? DepthToGrey(depth) : rgb;
    WriteRgbPng(args.overlay_path, BlendLabels(background, result.labels));
    std::fprintf(stderr, "wrote %s\n", args.overlay_path.c_str());
  }
  if (!args.json_path.empty()) {
    Json modes = Json::array();
    for (const Eigen::Vector3f& m : result.normal_modes) modes.push_back({m.x(), m.y(), m.z()});
    Json stages = Json::object();
    for (const auto& stage : result.stage_ms) stages[stage.first] = stage.second;
    Json planes = Json::array();
    for (const Plane& p : result.planes) planes.push_back(PlaneToJson(p));
    const Json json{
        {"tool", "vkslam planes"},
        {"frame",
         {{"depth", args.depth_path},
          {"rgb", args.rgb_path.empty() ? Json(nullptr) : Json(args.rgb_path)},
          {"width", depth.width},
          {"height", depth.height},
          {"pixels_with_depth", depth_count},
          {"depth_scale", args.depth_scale},
          {"intrinsics",
           {{"fx", intrinsics.fx},
            {"fy", intrinsics.fy},
            {"cx", intrinsics.cx},
            {"cy", intrinsics.cy}}}}},
        {"backend", EnumName(context.backend())},
        {"device", context.device_name()},
        {"conventions",
         "camera frame x right, y down, z forward, metres; plane n . x + d = 0 with n facing "
         "the camera (offset_m = d >= 0); label k is planes[k - 1], 0 = none; covariance of "
         "(nx, ny, nz, d), row-major; bbox inclusive pixel bounds"},
        {"min_plane_pixels", options.min_plane_pixels},
        {"labelled_pixels", labelled},
        {"stage_ms", stages},
        {"total_ms", total_ms},
        {"normal_modes", modes},
        {"planes", planes}};
    WriteJsonFile(args.json_path, json);
    std::fprintf(stderr, "wrote %s\n", args.json_path.c_str());
  }
  outputs.Commit();
  return 0;
}

}  // namespace tools
}  // namespace vkslam
