// Keyframe thumbnails for loop-candidate ranking (keyframe_signature.h).
#include "vkslam/host/graph/keyframe_signature.h"

#include <cmath>
#include <string>

#include "vkslam/engine/error.h"

namespace vkslam {
namespace {

// Subtracts the mean over the cells and scales to unit norm; all zero when the cells are equal.
void Normalise(std::array<float, KeyframeSignature::kCells>* cells) {
  double mean = 0.0;
  for (float c : *cells) mean += c;
  mean /= double(cells->size());
  double norm2 = 0.0;
  for (float& c : *cells) {
    c = float(c - mean);
    norm2 += double(c) * double(c);
  }
  const double scale = norm2 > 1e-18 ? 1.0 / std::sqrt(norm2) : 0.0;
  for (float& c : *cells) c = float(c * scale);
}

double Dot(const std::array<float, KeyframeSignature::kCells>& a,
           const std::array<float, KeyframeSignature::kCells>& b) {
  double sum = 0.0;
  for (size_t i = 0; i < a.size(); ++i) sum += double(a[i]) * double(b[i]);
  return sum;
}

}  // namespace

KeyframeSignature ComputeKeyframeSignature(const RgbImage& rgb, const DepthImageU16& depth,
                                           float depth_scale) {
  constexpr int kX = KeyframeSignature::kCellsX, kY = KeyframeSignature::kCellsY;
  if (rgb.width != depth.width || rgb.height != depth.height) {
    ThrowInvalidArgument("ComputeKeyframeSignature: colour " + std::to_string(rgb.width) + "x" +
                         std::to_string(rgb.height) + " and depth " + std::to_string(depth.width) +
                         "x" + std::to_string(depth.height) + " differ in size");
  }
  if (rgb.width < kX || rgb.height < kY || rgb.data.size() != size_t(rgb.width) * rgb.height ||
      depth.data.size() != size_t(depth.width) * depth.height) {
    ThrowInvalidArgument("ComputeKeyframeSignature: images of " + std::to_string(rgb.width) + "x" +
                         std::to_string(rgb.height) + " (need at least 32x24 with all pixels)");
  }
  if (!(std::isfinite(depth_scale) && depth_scale > 0.f)) {
    ThrowInvalidArgument("ComputeKeyframeSignature: depth_scale " + std::to_string(depth_scale) +
                         " must be finite and > 0");
  }
  KeyframeSignature s;
  std::array<bool, KeyframeSignature::kCells> has_depth{};
  double depth_sum = 0.0;
  int depth_cells = 0;
  size_t valid_pixels = 0;
  for (int cy = 0; cy < kY; ++cy) {
    const int v0 = cy * rgb.height / kY, v1 = (cy + 1) * rgb.height / kY;
    for (int cx = 0; cx < kX; ++cx) {
      const int u0 = cx * rgb.width / kX, u1 = (cx + 1) * rgb.width / kX;
      double intensity = 0.0, z = 0.0;
      int zn = 0;
      for (int v = v0; v < v1; ++v) {
        for (int u = u0; u < u1; ++u) {
          const Rgb8 c = rgb.at(u, v);
          intensity += 0.299 * c.r + 0.587 * c.g + 0.114 * c.b;
          const uint16_t d = depth.at(u, v);
          if (d > 0) z += d, ++zn;
        }
      }
      const int cell = cy * kX + cx;
      s.intensity[size_t(cell)] = float(intensity / double((v1 - v0) * (u1 - u0)) / 255.0);
      if (zn > 0) {
        s.depth[size_t(cell)] = float(z / zn / depth_scale);
        has_depth[size_t(cell)] = true;
        depth_sum += s.depth[size_t(cell)];
        ++depth_cells;
        valid_pixels += size_t(zn);
      }
    }
  }
  const float depth_mean = depth_cells > 0 ? float(depth_sum / depth_cells) : 0.f;
  for (size_t i = 0; i < s.depth.size(); ++i) {
    if (!has_depth[i]) s.depth[i] = depth_mean;
  }
  Normalise(&s.intensity);
  Normalise(&s.depth);
  s.valid_depth_fraction = float(double(valid_pixels) / double(depth.data.size()));
  return s;
}

double SignatureSimilarity(const KeyframeSignature& a, const KeyframeSignature& b) {
  return 0.5 * (Dot(a.intensity, b.intensity) + Dot(a.depth, b.depth));
}

}  // namespace vkslam
