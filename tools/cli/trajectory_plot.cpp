#include "trajectory_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace vkslam {
namespace tools {
namespace {

constexpr int kWidth = 1200, kHeight = 560, kPanel = 560, kMargin = 30;

void Line(RgbImage* image, double x0, double y0, double x1, double y1, Rgb8 colour) {
  // Sampled densely enough that neighbouring samples touch (one per pixel of length).
  const int steps = std::max(1, int(std::ceil(std::max(std::abs(x1 - x0), std::abs(y1 - y0)))));
  for (int s = 0; s <= steps; ++s) {
    const double a = double(s) / steps;
    const int x = int(std::lround(x0 + a * (x1 - x0))), y = int(std::lround(y0 + a * (y1 - y0)));
    for (int dy = 0; dy <= 1; ++dy) {
      for (int dx = 0; dx <= 1; ++dx) {
        if (x + dx >= 0 && x + dx < image->width && y + dy >= 0 && y + dy < image->height) {
          image->at(x + dx, y + dy) = colour;
        }
      }
    }
  }
}

void Frame(RgbImage* image, int left, int top, int right, int bottom) {
  const Rgb8 grey{160, 160, 160};
  Line(image, left, top, right, top, grey);
  Line(image, left, bottom, right, bottom, grey);
  Line(image, left, top, left, bottom, grey);
  Line(image, right, top, right, bottom, grey);
}

}  // namespace

RgbImage PlotTrajectoryEvaluation(const std::vector<Eigen::Vector3d>& ground_truth,
                                  const std::vector<Eigen::Vector3d>& estimate,
                                  const std::vector<double>& times,
                                  const std::vector<double>& errors, double rmse) {
  RgbImage image(kWidth, kHeight, Rgb8{255, 255, 255});
  // Top view: one scale for both axes, the union of both paths' bounding boxes centred.
  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  for (const auto* path : {&ground_truth, &estimate}) {
    for (const Eigen::Vector3d& p : *path) lo = lo.cwiseMin(p.head<2>()), hi = hi.cwiseMax(p.head<2>());
  }
  const double span = std::max({hi.x() - lo.x(), hi.y() - lo.y(), 1e-6});
  const Eigen::Vector2d centre = 0.5 * (lo + hi);
  const double scale = (kPanel - 2 * kMargin) / span;
  auto to_pixel = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector2d(kPanel / 2 + (p.x() - centre.x()) * scale,
                           kHeight / 2 - (p.y() - centre.y()) * scale);
  };
  Frame(&image, kMargin / 2, kMargin / 2, kPanel - kMargin / 2, kHeight - kMargin / 2);
  for (const auto& [path, colour] : {std::pair{&ground_truth, Rgb8{0, 150, 0}}, {&estimate, Rgb8{210, 0, 0}}}) {
    for (size_t k = 1; k < path->size(); ++k) {
      const Eigen::Vector2d a = to_pixel((*path)[k - 1]), b = to_pixel((*path)[k]);
      Line(&image, a.x(), a.y(), b.x(), b.y(), colour);
    }
  }
  // Error over time.
  const int left = kPanel + kMargin, right = kWidth - kMargin, top = kMargin, bottom = kHeight - kMargin;
  Frame(&image, left, top, right, bottom);
  if (times.size() >= 2 && times.size() == errors.size()) {
    const double t0 = times.front(), t1 = std::max(times.back(), t0 + 1e-9);
    const double e_max = std::max(*std::max_element(errors.begin(), errors.end()), 1e-12);
    auto x_of = [&](double t) { return left + (t - t0) / (t1 - t0) * (right - left); };
    auto y_of = [&](double e) { return bottom - e / e_max * (bottom - top); };
    Line(&image, left, y_of(rmse), right, y_of(rmse), Rgb8{170, 170, 170});
    for (size_t k = 1; k < times.size(); ++k) {
      Line(&image, x_of(times[k - 1]), y_of(errors[k - 1]), x_of(times[k]), y_of(errors[k]),
           Rgb8{0, 60, 220});
    }
  }
  return image;
}

}  // namespace tools
}  // namespace vkslam
