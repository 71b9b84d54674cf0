// host/ image and point-cloud files: round trips, real fixtures, and unreadable input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <iterator>

#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

using ::testing::HasSubstr;

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "vkslam_" + name;
}

TEST(ImageIo, BundledTumDepthFrameReads) {
  const DepthImageU16 depth = ReadDepthPng(BundledTumDepthFrames()[1]);
  EXPECT_EQ(depth.width, 640);
  EXPECT_EQ(depth.height, 480);
  size_t measured = 0;
  for (uint16_t d : depth.data) measured += d > 0;
  EXPECT_EQ(measured, 231098u);  // counted independently with Python's PNG decoder
  const RgbImage rgb = ReadRgbPng(DataPath("tum_fr1_xyz/rgb/1305031102.275326.png"));
  EXPECT_EQ(rgb.width, 640);
  EXPECT_EQ(rgb.height, 480);
}

TEST(ImageIo, DepthRoundTripIsBitExact) {
  DepthImageU16 depth(37, 11);
  for (size_t i = 0; i < depth.data.size(); ++i) depth.data[i] = uint16_t(i * 2654435761u >> 16);
  const std::string path = TempPath("roundtrip.png");
  WriteDepthPng(path, depth);
  EXPECT_EQ(ReadDepthPng(path).data, depth.data);
  std::remove(path.c_str());
}

TEST(ImageIo, BadFilesAreNamed) {
  ExpectError([] { ReadDepthPng("/nonexistent/depth.png"); }, Error::Category::kIo,
              "/nonexistent/depth.png");
  const std::string rgb = DataPath("tum_fr1_xyz/rgb/1305031102.275326.png");
  ExpectError([&] { ReadDepthPng(rgb); }, Error::Category::kInvalidArgument,
              "expected 16-bit greyscale");
  // A truncated copy of a real frame.
  std::ifstream in(BundledTumDepthFrames()[0], std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string cut = TempPath("truncated.png");
  std::ofstream(cut, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size() / 2));
  ExpectError([&] { ReadDepthPng(cut); }, Error::Category::kIo, "truncated.png");
  const std::string text = TempPath("not_a_png.png");
  std::ofstream(text) << "depth? no";
  ExpectError([&] { ReadDepthPng(text); }, Error::Category::kIo, "not_a_png.png");
  ExpectError([] { WriteDepthPng("/nonexistent/dir/out.png", DepthImageU16(2, 2, 1)); },
              Error::Category::kIo, "/nonexistent/dir/out.png");
  ExpectError([] { WriteDepthPng(TempPath("empty.png"), DepthImageU16()); },
              Error::Category::kInvalidArgument, "empty");
  std::remove(cut.c_str());
  std::remove(text.c_str());
}

TEST(ImageIo, NormalColouringAndPly) {
  Context& cpu = SharedContext(Backend::kCpu);
  const NormalMap map = ComputeNormals(cpu, ReadDepthPng(BundledTumDepthFrames()[1]),
                                       TumFreiburg1Intrinsics());
  const RgbImage colour = NormalsToColour(map);
  size_t black = 0, invalid = 0;
  for (size_t i = 0; i < map.valid.size(); ++i) {
    invalid += !map.valid[i];
    const Rgb8 c = colour.data[i];
    black += c.r == 0 && c.g == 0 && c.b == 0;
    if (map.valid[i]) {
      ASSERT_NEAR(c.r, (map.normals[i].x() + 1) / 2 * 255, 0.51) << i;
    }
  }
  EXPECT_GE(black, invalid);
  const std::string ply = TempPath("points.ply");
  WritePlyWithNormals(ply, map);
  std::ifstream in(ply, std::ios::binary);
  std::string line, header;
  while (std::getline(in, line) && line != "end_header") header += line + "\n";
  const size_t valid = std::count(map.valid.begin(), map.valid.end(), 1);
  EXPECT_THAT(header, HasSubstr("format binary_little_endian 1.0"));
  EXPECT_THAT(header, HasSubstr("element vertex " + std::to_string(valid)));
  const std::streampos body = in.tellg();
  in.seekg(0, std::ios::end);
  EXPECT_EQ(size_t(in.tellg() - body), valid * 7 * sizeof(float));
  std::remove(ply.c_str());
}

}  // namespace
}  // namespace vkslam::testing
