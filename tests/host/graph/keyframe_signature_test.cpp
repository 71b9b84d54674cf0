// Keyframe signatures (host/graph/keyframe_signature.h): one view scores 1 with itself and with
// itself under another exposure, a different view scores low, missing depth adds nothing, and
// bad input is a named error.
#include "vkslam/host/graph/keyframe_signature.h"

#include <gtest/gtest.h>

#include "vkslam/host/io/image_io.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam {
namespace {

using namespace vkslam::testing;

struct View {
  RgbImage rgb;
  DepthImageU16 depth;
};

View BundledView() {
  return {ReadRgbPng(DataPath("tum_fr1_xyz/rgb/1305031102.275326.png")),
          ReadDepthPng(DataPath("tum_fr1_xyz/depth/1305031102.262886.png"))};
}

TEST(KeyframeSignatureTest, SameViewScoresOneAlsoUnderAnotherExposure) {
  const View v = BundledView();
  const KeyframeSignature a = ComputeKeyframeSignature(v.rgb, v.depth, 5000.f);
  EXPECT_NEAR(SignatureSimilarity(a, a), 1.0, 1e-6);
  EXPECT_GT(a.valid_depth_fraction, 0.5f);
  RgbImage darker = v.rgb;  // 70 % exposure plus an offset: NCC ignores both
  for (Rgb8& c : darker.data) {
    c = {uint8_t(10 + c.r * 7 / 10), uint8_t(10 + c.g * 7 / 10), uint8_t(10 + c.b * 7 / 10)};
  }
  const KeyframeSignature b = ComputeKeyframeSignature(darker, v.depth, 5000.f);
  EXPECT_GT(SignatureSimilarity(a, b), 0.999);
}

TEST(KeyframeSignatureTest, AnotherViewScoresLow) {
  const View v = BundledView();
  View mirrored = v;  // the same content, mirrored left to right: another view of the world
  for (int y = 0; y < v.rgb.height; ++y) {
    for (int x = 0; x < v.rgb.width; ++x) {
      mirrored.rgb.at(x, y) = v.rgb.at(v.rgb.width - 1 - x, y);
      mirrored.depth.at(x, y) = v.depth.at(v.rgb.width - 1 - x, y);
    }
  }
  const double s =
      SignatureSimilarity(ComputeKeyframeSignature(v.rgb, v.depth, 5000.f),
                          ComputeKeyframeSignature(mirrored.rgb, mirrored.depth, 5000.f));
  EXPECT_LT(s, 0.5);
}

TEST(KeyframeSignatureTest, MissingDepthAddsNothing) {
  const View v = BundledView();
  const DepthImageU16 none(v.depth.width, v.depth.height, 0);
  const KeyframeSignature a = ComputeKeyframeSignature(v.rgb, none, 5000.f);
  EXPECT_EQ(a.valid_depth_fraction, 0.f);
  for (float d : a.depth) EXPECT_EQ(d, 0.f);
  // Only the intensity half counts: 0.5 with itself.
  EXPECT_NEAR(SignatureSimilarity(a, a), 0.5, 1e-6);
}

TEST(KeyframeSignatureTest, BadInputIsANamedError) {
  const View v = BundledView();
  ExpectError([&] { ComputeKeyframeSignature(v.rgb, DepthImageU16(64, 48), 5000.f); },
              Error::Category::kInvalidArgument, "differ in size");
  ExpectError([&] { ComputeKeyframeSignature(RgbImage(16, 12), DepthImageU16(16, 12), 5000.f); },
              Error::Category::kInvalidArgument, "at least 32x24");
  ExpectError([&] { ComputeKeyframeSignature(v.rgb, v.depth, 0.f); },
              Error::Category::kInvalidArgument, "depth_scale");
}

}  // namespace
}  // namespace vkslam
