// Half-resolution keyframe images (host/slam/keyframe_images.h): colour averaged, depth averaged
// over the near surface of each block, intrinsics of pyramid level 1, bad input named.
#include "vkslam/host/slam/keyframe_images.h"

#include <gtest/gtest.h>

#include "vkslam/tests/support/test_support.h"

namespace vkslam {
namespace {

using namespace vkslam::testing;

TEST(KeyframeImagesTest, BlocksAverageColourAndTheNearSurfacesDepth) {
  RgbImage rgb(5, 3);  // odd: the last column and row are dropped
  DepthImageU16 depth(5, 3, 0);
  rgb.at(0, 0) = {0, 0, 0}, rgb.at(1, 0) = {100, 10, 1};
  rgb.at(0, 1) = {200, 20, 2}, rgb.at(1, 1) = {100, 10, 1};
  depth.at(0, 0) = 5000, depth.at(1, 0) = 5100, depth.at(0, 1) = 0, depth.at(1, 1) = 5200;
  // Second block: a border between 1 m and 2 m keeps the near surface only.
  depth.at(2, 0) = 5000, depth.at(3, 0) = 10000, depth.at(2, 1) = 10000, depth.at(3, 1) = 5010;
  const PinholeIntrinsics k{500.f, 490.f, 2.f, 1.f};
  const KeyframeImages half = HalfResolution(rgb, depth, k, 0.05f);
  ASSERT_EQ(half.rgb.width, 2);
  ASSERT_EQ(half.rgb.height, 1);
  EXPECT_EQ(half.rgb.at(0, 0).r, 100);
  EXPECT_EQ(half.rgb.at(0, 0).g, 10);
  EXPECT_EQ(half.rgb.at(0, 0).b, 1);
  EXPECT_EQ(half.depth.at(0, 0), 5100);  // (5000 + 5100 + 5200) / 3, the hole left out
  EXPECT_EQ(half.depth.at(1, 0), 5005);  // 5000 and 5010, not the 2 m pixels
  EXPECT_EQ(half.intrinsics.fx, k.AtLevel(1).fx);
  EXPECT_EQ(half.intrinsics.cx, k.AtLevel(1).cx);
  EXPECT_EQ(half.intrinsics.cy, k.AtLevel(1).cy);
}

TEST(KeyframeImagesTest, BadInputIsANamedError) {
  const PinholeIntrinsics k{500.f, 500.f, 2.f, 1.f};
  ExpectError([&] { HalfResolution(RgbImage(4, 4), DepthImageU16(4, 2), k, 0.05f); },
              Error::Category::kInvalidArgument, "one size");
  ExpectError([&] { HalfResolution(RgbImage(1, 4), DepthImageU16(1, 4), k, 0.05f); },
              Error::Category::kInvalidArgument, "at least 2x2");
}

}  // namespace
}  // namespace vkslam
