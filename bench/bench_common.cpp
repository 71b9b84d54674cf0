#include "bench_common.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <limits>

namespace vkslam {
namespace bench {

Summary Summarize(std::vector<double> values) {
  Summary summary;
  if (values.empty()) return summary;
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  summary.count = static_cast<int>(n);
  summary.min = values.front();
  summary.max = values.back();
  summary.median = (n % 2 == 1) ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
  return summary;
}

double Percentile(std::vector<double> values, double p) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const double position = std::clamp(p, 0.0, 100.0) / 100.0 * double(values.size() - 1);
  const size_t below = static_cast<size_t>(std::floor(position));
  const size_t above = std::min(below + 1, values.size() - 1);
  const double t = position - double(below);
  return values[below] * (1.0 - t) + values[above] * t;
}

double Record::GbPerS() const {
  const Summary wall = Summarize(wall_ms);
  if (bytes_moved <= 0 || wall.count == 0 || wall.median <= 0) return 0;
  return bytes_moved / (wall.median * 1e-3) / 1e9;
}

double Record::RatioToBandwidth() const {
  const double gb_per_s = GbPerS();
  if (gb_per_s <= 0 || bandwidth_limit_gb_per_s <= 0) return 0;
  return gb_per_s / bandwidth_limit_gb_per_s;
}

nlohmann::json Record::ToJson() const {
  const Summary wall = Summarize(wall_ms);
  nlohmann::json j;
  j["kernel"] = kernel;
  j["impl"] = impl;
  j["device"] = device;
  j["threads"] = threads;
  j["width"] = width;
  j["height"] = height;
  j["warmup"] = warmup;
  j["runs"] = wall.count;
  j["median_ms"] = wall.median;
  j["min_ms"] = wall.min;
  j["max_ms"] = wall.max;
  j["wall_ms"] = wall_ms;
  if (!device_ms.empty()) {
    const Summary device = Summarize(device_ms);
    j["device_median_ms"] = device.median;
    j["device_min_ms"] = device.min;
    j["device_max_ms"] = device.max;
    j["device_ms"] = device_ms;
  }
  if (!reuse_wall_ms.empty()) {
    const Summary reuse = Summarize(reuse_wall_ms);
    nlohmann::json r;
    r["call"] = "ComputeNormals(..., NormalMap* out) into one NormalMap kept across calls";
    r["runs"] = reuse.count;
    r["median_ms"] = reuse.median;
    r["min_ms"] = reuse.min;
    r["max_ms"] = reuse.max;
    r["wall_ms"] = reuse_wall_ms;
    if (!reuse_device_ms.empty()) r["device_median_ms"] = Summarize(reuse_device_ms).median;
    if (bytes_moved > 0 && reuse.median > 0) {
      r["gb_per_s"] = bytes_moved / (reuse.median * 1e-3) / 1e9;
      if (bandwidth_limit_gb_per_s > 0) {
        r["ratio_to_bandwidth"] = r["gb_per_s"].get<double>() / bandwidth_limit_gb_per_s;
      }
    }
    j["reused_output"] = r;
  }
  if (bytes_moved > 0) {
    j["bytes_moved"] = bytes_moved;
    j["bytes_formula"] = bytes_formula;
    j["gb_per_s"] = GbPerS();
    if (!device_ms.empty()) {
      const double device_median = Summarize(device_ms).median;
      if (device_median > 0) j["device_gb_per_s"] = bytes_moved / (device_median * 1e-3) / 1e9;
    }
  }
  if (bandwidth_limit_gb_per_s > 0) {
    j["bandwidth_limit_gb_per_s"] = bandwidth_limit_gb_per_s;
    if (bytes_moved > 0) j["ratio_to_bandwidth"] = RatioToBandwidth();
  }
  if (!settings.empty()) j["settings"] = settings;
  if (!note.empty()) j["note"] = note;
  return j;
}

DepthFrame ResampleNearest(const DepthFrame& frame, int width, int height) {
  const int w = frame.depth.width;
  const int h = frame.depth.height;
  if (width == w && height == h) return frame;
  DepthFrame out;
  out.depth = DepthImageU16(width, height);
  for (int v = 0; v < height; ++v) {
    const int source_v = std::min(h - 1, static_cast<int>((v + 0.5) * h / height));
    for (int u = 0; u < width; ++u) {
      const int source_u = std::min(w - 1, static_cast<int>((u + 0.5) * w / width));
      out.depth.at(u, v) = frame.depth.at(source_u, source_v);
    }
  }
  const double sx = double(width) / w;
  const double sy = double(height) / h;
  out.intrinsics.fx = static_cast<float>(frame.intrinsics.fx * sx);
  out.intrinsics.fy = static_cast<float>(frame.intrinsics.fy * sy);
  out.intrinsics.cx = static_cast<float>((frame.intrinsics.cx + 0.5) * sx - 0.5);
  out.intrinsics.cy = static_cast<float>((frame.intrinsics.cy + 0.5) * sy - 0.5);
  out.depth_scale = frame.depth_scale;
  out.source = Format("%s, nearest-neighbour resampled from %dx%d", frame.source.c_str(), w, h);
  return out;
}

DepthImageF32 ToMetres(const DepthImageU16& depth, float depth_scale) {
  DepthImageF32 metres(depth.width, depth.height, 0.f);
  for (size_t i = 0; i < depth.data.size(); ++i) {
    metres.data[i] = depth.data[i] == 0 ? 0.f : float(depth.data[i]) / depth_scale;
  }
  return metres;
}

std::string Format(const char* format, ...) {
  va_list args;
  va_start(args, format);
  va_list copy;
  va_copy(copy, args);
  const int length = std::vsnprintf(nullptr, 0, format, copy);
  va_end(copy);
  std::string text(length > 0 ? size_t(length) : 0, '\0');
  if (length > 0) std::vsnprintf(&text[0], size_t(length) + 1, format, args);
  va_end(args);
  return text;
}

namespace {

std::string OrDash(double value, const char* format) {
  return value > 0 ? Format(format, value) : std::string("-");
}

}  // namespace

void PrintTable(const std::vector<Record>& records) {
  std::printf("%-18s %-18s %3s %-9s %9s %9s %9s %4s %9s %9s %7s %6s\n", "kernel", "impl",
              "thr", "size", "median_ms", "min_ms", "max_ms", "runs", "dev_ms", "reuse_ms",
              "GB/s", "%BW");
  std::printf("%s\n", std::string(121, '-').c_str());
  for (const Record& r : records) {
    const Summary wall = Summarize(r.wall_ms);
    const Summary device = Summarize(r.device_ms);
    const std::string size = r.width > 0 ? Format("%dx%d", r.width, r.height) : "-";
    const Summary reuse = Summarize(r.reuse_wall_ms);
    std::printf("%-18s %-18s %3d %-9s %9.3f %9.3f %9.3f %4d %9s %9s %7s %6s\n",
                r.kernel.c_str(), r.impl.c_str(), r.threads, size.c_str(), wall.median, wall.min,
                wall.max, wall.count,
                device.count > 0 ? Format("%.3f", device.median).c_str() : "-",
                reuse.count > 0 ? Format("%.3f", reuse.median).c_str() : "-",
                OrDash(r.GbPerS(), "%.2f").c_str(),
                OrDash(100.0 * r.RatioToBandwidth(), "%.1f").c_str());
  }
}

#ifdef VKSLAM_BENCH_HAVE_PEERS
PeerMatrix4 ToPeer(const Eigen::Isometry3d& T) {
  PeerMatrix4 m{};
  for (int i = 0; i < 16; ++i) m[size_t(i)] = T.matrix()(i / 4, i % 4);
  return m;
}

Eigen::Isometry3d FromPeer(const PeerMatrix4& m) {
  Eigen::Matrix4d e;
  for (int i = 0; i < 16; ++i) e(i / 4, i % 4) = m[size_t(i)];
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() =
      Eigen::Quaterniond(Eigen::Matrix3d(e.topLeftCorner<3, 3>())).normalized().toRotationMatrix();
  T.translation() = e.topRightCorner<3, 1>();
  return T;
}
#endif

}  // namespace bench
}  // namespace vkslam
