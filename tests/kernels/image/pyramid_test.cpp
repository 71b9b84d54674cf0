// BuildDepthPyramid: depth-aware reduction, sizes, parity, bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

class PyramidTest : public BackendTest {};

TEST_P(PyramidTest, SizesAndIntrinsicsFollowTheHeader) {
  const auto levels = BuildDepthPyramid(context(), DepthImageF32(641, 479, 1.f), {4, 0.05f});
  ASSERT_EQ(levels.size(), 4u);
  EXPECT_EQ(levels[1].width, 321);
  EXPECT_EQ(levels[1].height, 240);
  EXPECT_EQ(levels[3].width, 81);
  EXPECT_EQ(levels[3].height, 60);
  for (const auto& level : levels) {
    for (float z : level.data) ASSERT_FLOAT_EQ(z, 1.f);
  }
  const PinholeIntrinsics k = TumFreiburg1Intrinsics().AtLevel(1);
  EXPECT_FLOAT_EQ(k.fx, 517.3f / 2);
  EXPECT_FLOAT_EQ(k.cx, (318.6f + 0.5f) / 2 - 0.5f);
}

TEST_P(PyramidTest, NeverAveragesAcrossADepthEdge) {
  // Left half at 1 m, right half at 3 m, with the edge inside a 2x2 block (column 3 | 4 ... 5).
  DepthImageF32 depth(10, 4, 1.f);
  for (int v = 0; v < 4; ++v)
    for (int u = 5; u < 10; ++u) depth.at(u, v) = 3.f;
  depth.at(0, 0) = NAN;  // no measurement: skipped, not averaged
  depth.at(1, 0) = 0.f;
  const auto levels = BuildDepthPyramid(context(), depth, {2, 0.05f});
  const DepthImageF32& l1 = levels[1];
  EXPECT_FLOAT_EQ(l1.at(0, 0), 1.f);
  EXPECT_FLOAT_EQ(l1.at(2, 0), 1.f);  // block (4, 5): near depth 1 m wins, 3 m is dropped
  EXPECT_FLOAT_EQ(l1.at(3, 0), 3.f);
  EXPECT_EQ(levels[0].at(0, 0), 0.f) << "level 0 is the input with invalid set to 0";
  // A block of nothing stays nothing.
  const auto empty = BuildDepthPyramid(context(), DepthImageF32(4, 4, 0.f), {3, 0.05f});
  for (float z : empty[2].data) EXPECT_EQ(z, 0.f);
}

TEST_P(PyramidTest, MeanOfCloseDepths) {
  DepthImageF32 depth(2, 2, 0.f);
  depth.data = {2.00f, 2.02f, 2.04f, 0.f};
  const auto levels = BuildDepthPyramid(context(), depth, {2, 0.05f});
  EXPECT_NEAR(levels[1].data[0], 2.02f, 1e-6f);
}

TEST_P(PyramidTest, BadInput) {
  auto expect = [&](const DepthImageF32& d, const PyramidOptions& o, const std::string& fragment) {
    try {
      BuildDepthPyramid(context(), d, o);
      ADD_FAILURE() << "expected an error with '" << fragment << "'";
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr(fragment));
    }
  };
  expect(DepthImageF32(), {}, "empty");
  expect(DepthImageF32(4, 4, 1.f), {0, 0.05f}, "levels = 0");
  expect(DepthImageF32(1, 1, 1.f), {2, 0.05f}, "below 1x1");
  DepthImageF32 negative(4, 4, 1.f);
  negative.at(1, 2) = -1.f;
  expect(negative, {}, "(u=1, v=2) is negative");
  DepthImageF32 bad(4, 4, 1.f);
  bad.data.pop_back();
  expect(bad, {}, "has 15 pixels");
}

VKSLAM_INSTANTIATE_BACKENDS(PyramidTest);

class PyramidParityTest : public ParityTest {};

TEST_F(PyramidParityTest, RealFramesAgree) {
  for (const std::string& path : BundledTumDepthFrames()) {
    const DepthImageU16 raw = ReadDepthPng(path);
    DepthImageF32 frame(raw.width, raw.height);
    for (size_t i = 0; i < raw.data.size(); ++i) frame.data[i] = raw.data[i] / 5000.f;
    // The frame, and a 641x479 one wrapped from it: odd sizes on every level (the last row
    // and column of blocks read past the image).
    DepthImageF32 odd(641, 479);
    for (int v = 0; v < odd.height; ++v) {
      for (int u = 0; u < odd.width; ++u) {
        odd.data[size_t(v) * 641 + u] = frame.data[size_t(v % frame.height) * frame.width + u % frame.width];
      }
    }
    for (const DepthImageF32* image : {&frame, &odd}) {
      const DepthImageF32& depth = *image;
      const auto a = BuildDepthPyramid(cpu(), depth, {5, 0.05f});
      const auto b = BuildDepthPyramid(gpu(), depth, {5, 0.05f});
      ASSERT_EQ(a.size(), b.size());
      double worst = 0;
      for (size_t l = 0; l < a.size(); ++l) {
        ASSERT_EQ(a[l].width, b[l].width);
        for (size_t i = 0; i < a[l].data.size(); ++i) {
          ASSERT_EQ(a[l].data[i] > 0, b[l].data[i] > 0) << "level " << l << " pixel " << i;
          if (a[l].data[i] > 0) worst = std::max(worst, std::abs(double(a[l].data[i]) / b[l].data[i] - 1));
        }
      }
      EXPECT_LE(worst, kPyramidParityRelative) << path << " " << depth.width << "x" << depth.height;
      std::cout << "[parity] pyramid " << path.substr(path.rfind('/') + 1) << " " << depth.width
                << "x" << depth.height << ": max relative " << worst << "\n";
    }
  }
}

}  // namespace
}  // namespace vkslam::testing
