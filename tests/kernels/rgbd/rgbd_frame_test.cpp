// RgbdFrame: known answers (luma, depth scale, ramps, levels), CPU vs Vulkan parity on the
// bundled TUM pair, and bad input.
#include <cmath>

#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

RgbImage UniformRgb(int w, int h, Rgb8 colour) { return RgbImage(w, h, colour); }

class RgbdFrameTest : public BackendTest {};

TEST_P(RgbdFrameTest, LumaDepthAndLevelSizes) {
  const PinholeIntrinsics k{500.f, 500.f, 31.5f, 23.5f};
  DepthImageU16 depth(65, 47, 10000);  // 2 m at depth_scale 5000
  depth.at(3, 4) = 0;
  RgbdFrameOptions o;
  o.levels = 3;
  const RgbdFrame frame(context(), UniformRgb(65, 47, {200, 100, 50}), depth, k, o);
  ASSERT_EQ(frame.levels(), 3);
  EXPECT_EQ(frame.width(1), 33);
  EXPECT_EQ(frame.height(1), 24);
  EXPECT_EQ(frame.width(2), 17);
  EXPECT_EQ(frame.height(2), 12);
  const float luma = (0.299f * 200 + 0.587f * 100 + 0.114f * 50) / 255.f;
  for (int l = 0; l < 3; ++l) {
    const Image<float> intensity = frame.Intensity(l);
    const Image<Eigen::Vector2f> gradient = frame.Gradient(l);
    for (size_t i = 0; i < intensity.size(); ++i) {
      ASSERT_NEAR(intensity.data[i], luma, 1e-6) << "level " << l << " pixel " << i;
      ASSERT_EQ(gradient.data[i].norm(), 0.f) << "level " << l << " pixel " << i;
    }
  }
  const DepthImageF32 d0 = frame.Depth(0);
  EXPECT_EQ(d0.at(3, 4), 0.f);
  EXPECT_FLOAT_EQ(d0.at(10, 10), 2.f);
  const Vec4Image points = frame.Points(0);
  EXPECT_EQ(points.at(3, 4), Eigen::Vector4f::Zero());
  EXPECT_NEAR(points.at(10, 10).x(), (10 - 31.5f) * 2.f / 500.f, 1e-6);
  EXPECT_EQ(points.at(10, 10).w(), 1.f);
  // A fronto-parallel plane: normals face the camera.
  const Vec4Image normals = frame.Normals(1);
  EXPECT_NEAR(normals.at(10, 10).z(), -1.f, 1e-5);
}

TEST_P(RgbdFrameTest, GradientOfARampIsItsSlope) {
  const int w = 40, h = 30;
  RgbImage rgb(w, h);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) rgb.at(u, v) = {uint8_t(3 * u + 2 * v), uint8_t(3 * u + 2 * v), uint8_t(3 * u + 2 * v)};
  }
  RgbdFrameOptions o;
  o.levels = 2;
  const RgbdFrame frame(context(), rgb, DepthImageU16(w, h, 5000), {400.f, 400.f, 20.f, 15.f}, o);
  const Image<Eigen::Vector2f> g0 = frame.Gradient(0);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      // Grey levels are exact multiples of 1/255: 3 per column, 2 per row, inside and at borders.
      ASSERT_NEAR(g0.at(u, v).x(), 3.f / 255.f, 1e-6) << u << "," << v;
      ASSERT_NEAR(g0.at(u, v).y(), 2.f / 255.f, 1e-6) << u << "," << v;
    }
  }
  // One level down a pixel spans two: the slope per (coarse) pixel doubles.
  const Image<Eigen::Vector2f> g1 = frame.Gradient(1);
  EXPECT_NEAR(g1.at(5, 5).x(), 6.f / 255.f, 1e-6);
  EXPECT_NEAR(g1.at(5, 5).y(), 4.f / 255.f, 1e-6);
}

TEST_P(RgbdFrameTest, BilateralFilterKeepsPlanesAndEdges) {
  const int w = 48, h = 32;
  DepthImageU16 depth(w, h);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) depth.at(u, v) = u < 24 ? 5000 : 10000;  // 1 m | 2 m
  }
  RgbdFrameOptions o;
  o.levels = 1;
  o.bilateral.enabled = true;
  const RgbdFrame frame(context(), RgbImage(w, h), depth, {400.f, 400.f, 24.f, 16.f}, o);
  const DepthImageF32 d = frame.Depth(0);
  for (int v = 0; v < h; ++v) {
    ASSERT_NEAR(d.at(23, v), 1.f, 1e-6);  // the 1 m neighbours only: the step is kept
    ASSERT_NEAR(d.at(24, v), 2.f, 1e-6);
  }
}

TEST_P(RgbdFrameTest, RejectsBadInput) {
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  Context& c = context();
  RgbdFrameOptions three;
  three.levels = 3;
  ExpectError([&] { RgbdFrame(c, RgbImage(), DepthImageU16(64, 48), k); },
              Error::Category::kInvalidArgument, "colour image is empty");
  ExpectError([&] { RgbdFrame(c, RgbImage(64, 48), DepthImageU16(64, 40), k); },
              Error::Category::kInvalidArgument, "differ in size");
  RgbImage broken(64, 48);
  broken.data.pop_back();
  ExpectError([&] { RgbdFrame(c, broken, DepthImageU16(64, 48), k); },
              Error::Category::kInvalidArgument, "width x height");
  RgbdFrameOptions o;
  o.levels = 4;  // 64x48 -> 32x24 -> 16x12 -> 8x6: below 8x8
  ExpectError([&] { RgbdFrame(c, RgbImage(64, 48), DepthImageU16(64, 48), k, o); },
              Error::Category::kInvalidArgument, "below 8x8");
  o = three;
  o.bilateral.enabled = true;
  o.bilateral.radius = 9;
  ExpectError([&] { RgbdFrame(c, RgbImage(64, 48), DepthImageU16(64, 48), k, o); },
              Error::Category::kInvalidArgument, "RgbdFrameOptions::bilateral.radius = 9");
  o = three;
  o.depth_scale = 0.f;
  ExpectError([&] { RgbdFrame(c, RgbImage(64, 48), DepthImageU16(64, 48), k, o); },
              Error::Category::kInvalidArgument, "depth_scale");
  ExpectError([&] { RgbdFrame(c, RgbImage(64, 48), DepthImageU16(64, 48), {0.f, 1.f, 1.f, 1.f}, three); },
              Error::Category::kInvalidArgument, "fx");
  const RgbdFrame frame(c, RgbImage(64, 48), DepthImageU16(64, 48), k, three);
  ExpectError([&] { frame.Depth(3); }, Error::Category::kInvalidArgument, "level 3");
}

VKSLAM_INSTANTIATE_BACKENDS(RgbdFrameTest);

class RgbdFrameParityTest : public ParityTest {};

template <typename T, typename Diff>
void ExpectImagesClose(const Image<T>& a, const Image<T>& b, double tolerance, const Diff& diff,
                       const std::string& what) {
  ASSERT_EQ(a.width, b.width);
  ASSERT_EQ(a.height, b.height);
  double worst = 0.0;
  size_t worst_i = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d = diff(a.data[i], b.data[i]);
    if (!(d <= worst)) {
      worst = d;
      worst_i = i;
    }
  }
  EXPECT_LE(worst, tolerance) << what << ": worst at pixel " << worst_i;
}

TEST_F(RgbdFrameParityTest, TumFrameAllLevels) {
  const RgbImage rgb = ReadRgbPng(DataPath("tum_fr1_xyz/rgb/1305031102.275326.png"));
  const DepthImageU16 depth = ReadDepthPng(DataPath("tum_fr1_xyz/depth/1305031102.262886.png"));
  for (const bool filter : {false, true}) {
    RgbdFrameOptions o;
    o.bilateral.enabled = filter;
    const RgbdFrame a(cpu(), rgb, depth, TumFreiburg1Intrinsics(), o);
    const RgbdFrame b(gpu(), rgb, depth, TumFreiburg1Intrinsics(), o);
    for (int l = 0; l < a.levels(); ++l) {
      const std::string what = std::string(filter ? "filtered" : "raw") + " level " + std::to_string(l);
      ExpectImagesClose(a.Depth(l), b.Depth(l), kFrameParityRelative, [](float x, float y) {
        if ((x == 0.f) != (y == 0.f)) return 1e9;  // valid masks must be identical
        return std::abs(double(x) - y) / std::max(1e-30, double(std::abs(x)));
      }, what + " depth");
      ExpectImagesClose(a.Intensity(l), b.Intensity(l), kFrameParityAbs,
                        [](float x, float y) { return std::abs(double(x) - y); }, what + " intensity");
      ExpectImagesClose(a.Gradient(l), b.Gradient(l), kFrameParityAbs,
                        [](const Eigen::Vector2f& x, const Eigen::Vector2f& y) {
                          return double((x - y).cwiseAbs().maxCoeff());
                        }, what + " gradient");
      // Points follow the depths: relative to z (the bilateral filter's exp() differs by ulps).
      ExpectImagesClose(a.Points(l), b.Points(l), kFrameParityRelative,
                        [](const Eigen::Vector4f& x, const Eigen::Vector4f& y) {
                          return double((x - y).cwiseAbs().maxCoeff()) / std::max(1.0f, x.z());
                        }, what + " points");
      ExpectImagesClose(a.Normals(l), b.Normals(l), kNormalParityMaxAngleRad,
                        [](const Eigen::Vector4f& x, const Eigen::Vector4f& y) {
                          const bool vx = x.head<3>().squaredNorm() > 0, vy = y.head<3>().squaredNorm() > 0;
                          if (vx != vy) return 1e9;
                          return vx ? AngleRad(x, y) : 0.0;
                        }, what + " normals");
    }
  }
}

}  // namespace
}  // namespace vkslam::testing
