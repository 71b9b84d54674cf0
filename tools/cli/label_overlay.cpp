#include "label_overlay.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "vkslam/engine/error.h"

namespace vkslam {
namespace tools {
namespace {

uint8_t ToByte(float x) { return uint8_t(std::lround(std::clamp(x, 0.f, 255.f))); }

}  // namespace

Rgb8 LabelColour(uint16_t label) {
  if (label == 0) return {};
  const double hue = std::fmod(double(label - 1) * 137.50776405003785, 360.0) / 60.0;
  const double value = (label / 4) % 2 == 0 ? 1.0 : 0.75;
  const int sector = int(hue) % 6;
  const double f = hue - std::floor(hue);
  const double rise = value * f, fall = value * (1.0 - f);
  double r = 0, g = 0, b = 0;
  switch (sector) {
    case 0: r = value, g = rise; break;
    case 1: r = fall, g = value; break;
    case 2: g = value, b = rise; break;
    case 3: g = fall, b = value; break;
    case 4: r = rise, b = value; break;
    default: r = value, b = fall; break;
  }
  return {ToByte(float(255 * r)), ToByte(float(255 * g)), ToByte(float(255 * b))};
}

RgbImage DepthToGrey(const DepthImageU16& depth) {
  RgbImage grey(depth.width, depth.height);
  std::vector<uint16_t> valid;
  valid.reserve(depth.data.size());
  for (uint16_t d : depth.data) {
    if (d != 0) valid.push_back(d);
  }
  if (valid.empty()) return grey;
  const size_t lo_k = valid.size() / 100, hi_k = valid.size() - 1 - valid.size() / 100;
  std::nth_element(valid.begin(), valid.begin() + lo_k, valid.end());
  const float near = valid[lo_k];
  std::nth_element(valid.begin(), valid.begin() + hi_k, valid.end());
  const float far = std::max(float(valid[hi_k]), near + 1.f);
  for (size_t i = 0; i < depth.data.size(); ++i) {
    if (depth.data[i] == 0) continue;
    const float t = std::clamp((float(depth.data[i]) - near) / (far - near), 0.f, 1.f);
    const uint8_t g = ToByte(230.f - 170.f * t);
    grey.data[i] = {g, g, g};
  }
  return grey;
}

RgbImage BlendLabels(const RgbImage& background, const Image<uint16_t>& labels, float alpha,
                     float boundary_gain) {
  if (background.empty() || labels.empty() || background.width != labels.width ||
      background.height != labels.height || background.data.size() != labels.data.size()) {
    throw Error(Error::Category::kInvalidArgument,
                "BlendLabels: background is " + std::to_string(background.width) + "x" +
                    std::to_string(background.height) + " but labels are " +
                    std::to_string(labels.width) + "x" + std::to_string(labels.height) +
                    "; both must be the same non-empty size");
  }
  alpha = std::clamp(alpha, 0.f, 1.f);
  boundary_gain = std::clamp(boundary_gain, 0.f, 1.f);
  RgbImage out = background;
  const int w = labels.width, h = labels.height;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const uint16_t l = labels.at(u, v);
      if (l == 0) continue;
      const Rgb8 c = LabelColour(l);
      const Rgb8 b = background.at(u, v);
      float gain = 1.f;
      if ((u > 0 && labels.at(u - 1, v) != l) || (u + 1 < w && labels.at(u + 1, v) != l) ||
          (v > 0 && labels.at(u, v - 1) != l) || (v + 1 < h && labels.at(u, v + 1) != l)) {
        gain = boundary_gain;
      }
      out.at(u, v) = {ToByte(gain * ((1 - alpha) * b.r + alpha * c.r)),
                      ToByte(gain * ((1 - alpha) * b.g + alpha * c.g)),
                      ToByte(gain * ((1 - alpha) * b.b + alpha * c.b))};
    }
  }
  return out;
}

}  // namespace tools
}  // namespace vkslam
