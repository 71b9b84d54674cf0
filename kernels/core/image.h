// Image containers passed to and returned by kernels.
//
// Row-major, tightly packed: pixel (u, v) = (column, row) lives at data[v * width + u].
// The library never modifies an image it is given; results are new images.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace vkslam {

template <typename T>
struct Image {
  int width = 0;
  int height = 0;
  std::vector<T> data;

  Image() = default;
  Image(int w, int h, T fill = T()) : width(w), height(h), data(size_t(w) * size_t(h), fill) {}

  size_t size() const { return data.size(); }
  bool empty() const { return width <= 0 || height <= 0; }
  T& at(int u, int v) { return data[size_t(v) * size_t(width) + size_t(u)]; }
  const T& at(int u, int v) const { return data[size_t(v) * size_t(width) + size_t(u)]; }
};

// Raw sensor depth, e.g. TUM / Kinect PNG: metres = value / depth_scale, 0 = no measurement.
using DepthImageU16 = Image<uint16_t>;
// Depth in metres. 0, negative-free; NaN / +-inf mark "no measurement" (ROS REP 117).
using DepthImageF32 = Image<float>;
// One vec4 per pixel (see each kernel for the meaning of the four components).
using Vec4Image = Image<Eigen::Vector4f>;
using MaskImage = Image<uint8_t>;

// One 8-bit sRGB pixel, channels in file order.
struct Rgb8 {
  uint8_t r = 0;
  uint8_t g = 0;
  uint8_t b = 0;
};
static_assert(sizeof(Rgb8) == 3, "Rgb8 must be tightly packed so RgbImage rows match PNG rows");
using RgbImage = Image<Rgb8>;

}  // namespace vkslam
